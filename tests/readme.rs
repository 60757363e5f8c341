//! The README's scene table must not drift from the code: every default it
//! lists is the value a scene that leaves the field out gets.

use tissue::scene::Scene;

/// `(dotted key, default literal)` of every row of the README's scene table
/// whose default is a value (not "absent"). A row may list several keys of
/// one table (`model.s0`, `ka`): the later ones take the first one's table.
fn readme_defaults() -> Vec<(String, String)> {
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap();
    let table = readme
        .split("| field | default | meaning |")
        .nth(1)
        .expect("the README has a scene table");
    let mut out = Vec::new();
    for line in table.lines().skip(2) {
        let cells: Vec<&str> = line.split(" | ").collect();
        if !line.starts_with('|') || cells.len() < 3 {
            break;
        }
        let keys: Vec<&str> = cells[0]
            .trim_start_matches("| ")
            .split(", ")
            .map(|k| k.trim_matches('`'))
            .collect();
        if keys[0].starts_with('[') {
            continue;
        }
        let values: Vec<&str> = cells[1].split(", ").collect();
        assert_eq!(keys.len(), values.len(), "row {line}");
        let table = keys[0].rsplit_once('.').map(|(t, _)| t);
        for (i, (k, v)) in keys.iter().zip(&values).enumerate() {
            let key = match (i, table) {
                (0, _) | (_, None) => k.to_string(),
                (_, Some(t)) => format!("{t}.{k}"),
            };
            out.push((key, v.to_string()));
        }
    }
    out
}

#[test]
fn the_readme_scene_table_gives_the_code_defaults() {
    let scene = Scene::from_text("", "empty scene", &[]).unwrap();
    let resolved: toml::Table = scene.to_toml().parse().unwrap();
    let rows = readme_defaults();
    assert!(rows.len() >= 25, "only {} rows read", rows.len());
    for (key, literal) in rows {
        // A table left out of `scene.toml` at its default (`[output]`): the
        // README's value set explicitly must give the same scene.
        if resolved.get(key.split('.').next().unwrap()).is_none() {
            let set = Scene::from_text("", "set", &[format!("{key}={literal}")])
                .unwrap_or_else(|e| panic!("README field {key} = {literal}: {e}"));
            assert_eq!(
                set, scene,
                "README gives {key} = {literal}, not the default"
            );
            continue;
        }
        let mut v = toml::Value::Table(resolved.clone());
        for part in key.split('.') {
            v = v
                .get(part)
                .unwrap_or_else(|| panic!("README field {key} is not a scene field"))
                .clone();
        }
        let expected: toml::Value =
            format!("x = {literal}").parse::<toml::Table>().unwrap()["x"].clone();
        let same = match (
            v.as_float().or(v.as_integer().map(|i| i as f64)),
            expected
                .as_float()
                .or(expected.as_integer().map(|i| i as f64)),
        ) {
            (Some(a), Some(b)) => a == b,
            _ => v == expected,
        };
        assert!(same, "README gives {key} = {literal}, the code {v}");
    }
}

/// A help line or README cell in one form: backticks, the README's
/// "(below)" pointers and a final full stop dropped, the first letter
/// small, runs of white space one space.
fn normalised(text: &str) -> String {
    let t = text.replace('`', "").replace(" (below)", "");
    let t = t.trim().trim_end_matches('.');
    let mut c = t.chars();
    let first = c
        .next()
        .map(|f| f.to_lowercase().to_string())
        .unwrap_or_default();
    (first + c.as_str())
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
}

/// Every command's first help line says what the README's command table
/// says it does (the first row of a command listed twice).
#[test]
fn each_commands_help_opens_with_its_readme_row() {
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap();
    let table = readme
        .split("| command | what it does |")
        .nth(1)
        .expect("the README has a command table");
    let mut rows: Vec<(String, String)> = Vec::new();
    for line in table.lines().skip(2) {
        let Some(rest) = line.strip_prefix("| `tissue ") else {
            if line.starts_with("| `cargo") || line.starts_with("| `import tissue") {
                continue;
            }
            break;
        };
        let command = rest.split([' ', '`']).next().unwrap().to_string();
        let cell = rest.split("` | ").nth(1).unwrap().trim_end_matches('|');
        if !rows.iter().any(|(c, _)| *c == command) {
            rows.push((command, normalised(cell)));
        }
    }
    let commands = [
        "run",
        "compare",
        "accuracy",
        "stability",
        "events",
        "analyze",
        "render",
        "export",
        "check",
        "sweep",
    ];
    for c in commands {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_tissue"))
            .args([c, "--help"])
            .output()
            .unwrap();
        assert!(o.status.success());
        let help = String::from_utf8_lossy(&o.stdout);
        // The first paragraph (clap wraps nothing at this width).
        let first = help.split("\n\n").next().unwrap().replace('\n', " ");
        let row = rows
            .iter()
            .find(|(r, _)| r == c)
            .unwrap_or_else(|| panic!("the README's command table has no row for {c}"));
        assert_eq!(
            normalised(&first),
            row.1,
            "tissue {c} --help against the README"
        );
    }
    assert_eq!(rows.len(), commands.len(), "{rows:?}");
}
