//! The words of a scene's errors: serde's type names said as a user says
//! them, the nearest valid key for an unknown one, and which `--set`
//! argument an error is about.

/// serde's message `message` about the field at `path` in the user's
/// terms: types in words ("expected a number", not "expected f64"), and
/// for an unknown field the nearest valid key (`did you mean
/// \`model.s0\`?`) before the list of valid ones.
pub(super) fn field_message(message: &str, path: &str) -> String {
    let mut m = message.to_string();
    for (rust, words) in [
        ("expected f64", "expected a number"),
        ("expected f32", "expected a number"),
        ("expected u64", "expected a whole number >= 0"),
        ("expected u32", "expected a whole number >= 0"),
        ("expected usize", "expected a whole number >= 0"),
        ("expected i64", "expected a whole number"),
        ("expected a boolean", "expected true or false"),
        ("expected a string", "expected text in quotes"),
    ] {
        m = m.replace(rust, words);
    }
    if let Some(rest) = m.strip_prefix("unknown field `") {
        let name = rest.split('`').next().unwrap_or("");
        let valid = expected_names(rest);
        if let Some(best) = nearest(name, &valid) {
            let parent = path.rsplit_once('.').map_or("", |(p, _)| p);
            let key = match parent {
                "" => best.to_string(),
                p => format!("{p}.{best}"),
            };
            let list = rest.split_once(", ").map_or("", |(_, l)| l);
            return format!("unknown field `{name}`; did you mean `{key}`? ({list})");
        }
    }
    m
}

/// The names serde lists after "expected" (`` `a`, `b` `` or `` `a` or
/// `b` ``).
fn expected_names(text: &str) -> Vec<&str> {
    let list = text.split_once("expected").map_or("", |(_, l)| l);
    list.split('`').skip(1).step_by(2).collect()
}

/// The name of `valid` closest to `name` in edits (insertions, deletions,
/// substitutions, swaps), when it is close enough to be a slip: at most a
/// third of the longer name, and at least one edit allowed.
fn nearest<'a>(name: &str, valid: &[&'a str]) -> Option<&'a str> {
    let (best, d) = valid
        .iter()
        .map(|v| (*v, edits(name, v)))
        .min_by_key(|&(_, d)| d)?;
    let allowed = (name.chars().count().max(best.chars().count()) / 3).max(1);
    (d <= allowed).then_some(best)
}

/// Edits from `a` to `b`: insertions, deletions, substitutions and
/// swaps of two neighbours (the optimal string alignment distance).
fn edits(a: &str, b: &str) -> usize {
    let (a, b): (Vec<char>, Vec<char>) = (a.chars().collect(), b.chars().collect());
    let mut d = vec![vec![0usize; b.len() + 1]; a.len() + 1];
    for (i, row) in d.iter_mut().enumerate() {
        row[0] = i;
    }
    for (j, cell) in d[0].iter_mut().enumerate() {
        *cell = j;
    }
    for i in 1..=a.len() {
        for j in 1..=b.len() {
            let cost = usize::from(a[i - 1] != b[j - 1]);
            let mut best = (d[i - 1][j] + 1)
                .min(d[i][j - 1] + 1)
                .min(d[i - 1][j - 1] + cost);
            if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                best = best.min(d[i - 2][j - 2] + 1);
            }
            d[i][j] = best;
        }
    }
    d[a.len()][b.len()]
}

/// The `KEY=VALUE` argument of `overrides` that set the field at `path`
/// (the field itself, a table holding it, or a field inside it), the last
/// one when several did.
pub(super) fn override_of<'a>(overrides: &'a [String], path: &str) -> Option<&'a str> {
    overrides.iter().rev().map(String::as_str).find(|o| {
        let key = o.split_once('=').map_or(*o, |(k, _)| k).trim();
        key == path || path.starts_with(&format!("{key}.")) || key.starts_with(&format!("{path}."))
    })
}

/// The `KEY=VALUE` argument of `overrides` whose key a relation's text
/// (what a field must be) names, when the field itself was not set: the
/// user changed the other side of the relation.
pub(super) fn override_named_in<'a>(overrides: &'a [String], text: &str) -> Option<&'a str> {
    overrides.iter().rev().map(String::as_str).find(|o| {
        let key = o.split_once('=').map_or(*o, |(k, _)| k).trim();
        key.contains('.') && text.contains(key)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_slip_gets_the_nearest_key_and_types_are_words() {
        let m = field_message(
            "unknown field `s00`, expected one of `kind`, `s0`, `v0`",
            "model.s00",
        );
        assert_eq!(
            m,
            "unknown field `s00`; did you mean `model.s0`? (expected one of `kind`, `s0`, `v0`)"
        );
        let far = field_message("unknown field `xyzzy`, expected `a` or `b`", "xyzzy");
        assert_eq!(far, "unknown field `xyzzy`, expected `a` or `b`");
        assert_eq!(
            field_message("invalid type: string \"x\", expected u64", "seed"),
            "invalid type: string \"x\", expected a whole number >= 0"
        );
        assert_eq!(edits("kitten", "sitting"), 3);
        assert_eq!(edits("modle", "model"), 1);
    }

    #[test]
    fn the_override_behind_an_error_is_found() {
        let o = vec![
            "model.s0=3.9".to_string(),
            "cycling={ tau_delta = 3 }".into(),
        ];
        assert_eq!(override_of(&o, "model.s0"), Some("model.s0=3.9"));
        assert_eq!(
            override_of(&o, "cycling.tau_delta"),
            Some("cycling={ tau_delta = 3 }")
        );
        assert_eq!(override_of(&o, "model.v0"), None);
        assert_eq!(
            override_named_in(&o, "a finite number >= model.s0 = 3.9"),
            Some("model.s0=3.9")
        );
    }
}
