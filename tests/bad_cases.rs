//! Every case in `cases/bad/` is refused with the message written beside it
//! (`NAME.expected` holds a text the error must contain).

use dem_core::case::{Readers, Resolved, load_case_file};
use std::path::Path;

#[test]
fn every_bad_case_gives_its_message() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/bad");
    let mut checked = 0;
    let mut failures = Vec::new();
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let expected = std::fs::read_to_string(path.with_extension("expected"))
            .unwrap_or_else(|_| panic!("{} has no .expected file", path.display()));
        let expected = expected.trim();
        let got = load_case_file(&path, &[]).and_then(|lc| Resolved::new(&lc, &Readers::files()));
        match got {
            Ok(_) => failures.push(format!("{}: accepted, expected error containing {expected:?}", path.display())),
            Err(e) if !e.to_string().contains(expected) => {
                failures.push(format!("{}:\n   got      {e}\n   expected {expected}", path.display()))
            }
            Err(_) => {}
        }
        checked += 1;
    }
    assert!(checked >= 20, "only {checked} bad cases found");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
