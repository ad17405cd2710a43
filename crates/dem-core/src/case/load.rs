//! Reading a case: TOML text -> table -> `--set` overrides -> [`Case`], with errors that
//! name the file, the field (dotted path) and the reason.

use super::Case;
use crate::error::{DemError, Result};
use std::path::{Path, PathBuf};

/// A case as loaded: the parsed value, its text (stored in results) and its folder (file
/// paths in the case are relative to it).
#[derive(Clone, Debug, PartialEq)]
pub struct LoadedCase {
    /// The case.
    pub case: Case,
    /// The TOML text after overrides.
    pub text: String,
    /// Folder of the case file (or the current folder).
    pub dir: PathBuf,
    /// Name of the source (file name, or `<dict>`).
    pub source: String,
}

impl LoadedCase {
    /// The case after overrides and defaults, as JSON: what a result records
    /// (`RunInfo::resolved_case_json`), so two runs of the same settings compare equal.
    pub fn resolved_json(&self) -> String {
        serde_json::to_string(&self.case).unwrap_or_default()
    }
}

/// Reads and parses `path`, applying `overrides` (`key.path=value`).
pub fn load_case_file(path: &Path, overrides: &[String]) -> Result<LoadedCase> {
    let source = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| DemError::invalid(source.clone(), format!("cannot read the case file: {e}")))?;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let mut lc = load_case_str(&text, overrides, &source, dir)?;
    if lc.case.name.is_none() {
        lc.case.name = path.file_stem().map(|s| s.to_string_lossy().into_owned());
    }
    Ok(lc)
}

/// Parses case text; `source` names it in errors, `dir` resolves its relative paths.
pub fn load_case_str(text: &str, overrides: &[String], source: &str, dir: PathBuf) -> Result<LoadedCase> {
    let mut table: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| DemError::invalid(source, format!("not valid TOML: {}", e.message())))?;
    for o in overrides {
        apply_override(&mut table, o).map_err(|r| DemError::invalid(format!("--set {o}"), r))?;
    }
    let case = case_from_table(table.clone(), source)?;
    Ok(LoadedCase {
        case,
        text: toml::to_string(&table).unwrap_or_else(|_| text.to_string()),
        dir,
        source: source.into(),
    })
}

/// Deserialises a table into a [`Case`], naming the dotted path of a bad field.
pub fn case_from_table(table: toml::Table, source: &str) -> Result<Case> {
    let value = toml::Value::Table(table);
    serde_path_to_error::deserialize::<_, Case>(value).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner().to_string();
        // toml appends the path it saw ("in `a.b`"); the path is named once, in front.
        let inner = inner.lines().filter(|l| !l.trim_start().starts_with("in `")).collect::<Vec<_>>().join(" ");
        let inner = inner.trim().to_string();
        if path == "." || path.is_empty() {
            DemError::invalid(source, inner)
        } else {
            DemError::invalid(format!("{source}: {path}"), inner)
        }
    })
}

/// Sets `a.b.c = value` in `table`; the value is read as TOML (number, bool, array,
/// quoted string) and otherwise taken as a bare string.
pub fn apply_override(table: &mut toml::Table, o: &str) -> std::result::Result<(), String> {
    let (key, raw) = o.split_once('=').ok_or("expected key.path=value")?;
    let key = key.trim();
    if key.is_empty() || key.split('.').any(str::is_empty) {
        return Err("the key path is empty or has an empty part".into());
    }
    let value = match format!("v = {}", raw.trim()).parse::<toml::Table>() {
        Ok(mut t) => t.remove("v").ok_or("no value")?,
        Err(_) => toml::Value::String(raw.trim().to_string()),
    };
    let parts: Vec<&str> = key.split('.').collect();
    let mut cur = table;
    for p in &parts[..parts.len() - 1] {
        let entry = cur.entry(p.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
        cur = match entry {
            toml::Value::Table(t) => t,
            _ => return Err(format!("`{p}` is not a table")),
        };
    }
    cur.insert(parts[parts.len() - 1].to_string(), value);
    Ok(())
}
