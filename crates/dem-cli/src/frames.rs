//! Numbered frame files in a folder (`frame_0000.png`, `frame_0001.vtu`...), the shape that
//! movie tools expect (`ffmpeg -i frame_%04d.png`, ParaView's file series).

use crate::CliError;
use std::path::{Path, PathBuf};

/// The name of frame `k` with extension `ext`.
pub fn frame_name(k: usize, ext: &str) -> String {
    format!("frame_{k:04}.{ext}")
}

/// Creates the folder `dir` (and its parents) for frames; `flag` names the option it came from.
pub fn create_folder(dir: &Path, flag: &str) -> Result<(), CliError> {
    if dir.exists() && !dir.is_dir() {
        return Err(CliError::input(format!("{flag} {}: exists and is not a folder", dir.display())));
    }
    std::fs::create_dir_all(dir)
        .map_err(|e| CliError::failure(format!("{flag} {}: cannot create the folder: {e}", dir.display())))
}

/// Removes the frames `frame_NNNN.ext` of `dir` numbered `count` and above: left by an earlier,
/// longer sequence, they would play after the new one. Only names of exactly that shape are
/// touched. Returns how many were removed.
pub fn remove_stale(dir: &Path, count: usize, ext: &str) -> Result<usize, CliError> {
    let entries =
        std::fs::read_dir(dir).map_err(|e| CliError::failure(format!("cannot list {}: {e}", dir.display())))?;
    let mut stale: Vec<PathBuf> = Vec::new();
    for e in entries.flatten() {
        let name = e.file_name();
        let Some(number) = name
            .to_str()
            .and_then(|n| n.strip_prefix("frame_"))
            .and_then(|n| n.strip_suffix(ext))
            .and_then(|n| n.strip_suffix('.'))
        else {
            continue;
        };
        if number.len() >= 4
            && number.bytes().all(|b| b.is_ascii_digit())
            && number.parse::<usize>().is_ok_and(|k| k >= count)
        {
            stale.push(e.path());
        }
    }
    for p in &stale {
        std::fs::remove_file(p)
            .map_err(|e| CliError::failure(format!("cannot remove the stale frame {}: {e}", p.display())))?;
    }
    Ok(stale.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_frames_beyond_the_count_are_removed() {
        let d = std::env::temp_dir().join(format!("dem-cli-frames-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        create_folder(&d.join("f"), "-o").unwrap();
        let f = d.join("f");
        for name in [
            "frame_0000.png",
            "frame_0001.png",
            "frame_0002.png",
            "frame_0010.png",
            "frame_0003.vtu",
            "frame_x.png",
            "notes.png",
        ] {
            std::fs::write(f.join(name), "x").unwrap();
        }
        assert_eq!(remove_stale(&f, 2, "png").unwrap(), 2);
        let mut left: Vec<String> =
            std::fs::read_dir(&f).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
        left.sort();
        assert_eq!(left, ["frame_0000.png", "frame_0001.png", "frame_0003.vtu", "frame_x.png", "notes.png"]);
        assert_eq!(frame_name(12, "vtu"), "frame_0012.vtu");
        let e = create_folder(&f.join("notes.png"), "-o").err().unwrap();
        assert!(e.message.contains("not a folder"));
    }
}
