//! `--set key.path=value` overrides of a scene's TOML table, and the line
//! and column of a TOML error.

use super::SceneError;

/// The 1-based line and column of byte `offset` of `text`.
pub(super) fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

/// `key=value` as `--set` takes it, the value written as a TOML literal
/// (strings quoted, so `"3.9"` stays text; a table inline), which
/// [`apply_override`] reads back as exactly `value`: what a sweep's axes
/// and the Python module pass to a scene.
pub fn override_argument(key: &str, value: &toml::Value) -> String {
    format!("{key}={}", literal(value))
}

/// `value` as a TOML literal on one line.
fn literal(value: &toml::Value) -> String {
    match value {
        toml::Value::Table(t) => {
            let inner: Vec<String> = t
                .iter()
                .map(|(k, v)| format!("{k} = {}", literal(v)))
                .collect();
            format!("{{ {} }}", inner.join(", "))
        }
        other => other.to_string(),
    }
}

/// Applies `key.path=value` to the table. The value is read as a TOML value
/// (`3.9`, `true`, `"text"`, `[1, 2]`); anything that is not valid TOML is
/// taken as a string, so `model.kind=avm` works unquoted.
pub(super) fn apply_override(table: &mut toml::Table, argument: &str) -> Result<(), SceneError> {
    let fail = |message: &str| SceneError::Override {
        argument: argument.to_string(),
        message: message.to_string(),
    };
    let (key, raw) = argument
        .split_once('=')
        .ok_or_else(|| fail("expected KEY=VALUE, for example model.s0=3.9"))?;
    let path: Vec<&str> = key.trim().split('.').collect();
    if path.iter().any(|p| p.is_empty()) {
        return Err(fail(
            "the key must be a dotted path of names, for example model.s0",
        ));
    }
    if raw.trim().parse::<f64>().is_ok_and(|x| x.is_infinite())
        && !raw.trim().trim_start_matches(['+', '-']).starts_with("inf")
    {
        return Err(fail(&format!(
            "{} is beyond the largest number (about 1.8e308)",
            raw.trim()
        )));
    }
    let value = match format!("v = {}", raw.trim()).parse::<toml::Table>() {
        Ok(mut t) => t
            .remove("v")
            .unwrap_or_else(|| toml::Value::String(raw.to_string())),
        Err(_) => toml::Value::String(raw.trim().to_string()),
    };
    let (last, parents) = path.split_last().ok_or_else(|| fail("empty key"))?;
    let mut cur = table;
    for p in parents {
        let entry = cur
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        cur = entry
            .as_table_mut()
            .ok_or_else(|| fail(&format!("`{p}` is a value, not a table")))?;
    }
    cur.insert(last.to_string(), value);
    Ok(())
}
