//! Settings a scene accepts that do nothing in it, or will not do what they
//! say: said as warnings, the run going on.

use super::overrides::apply_override;
use super::{ModelKind, Scene};

/// A key (or a table's prefix), who reads it, and whether a model does.
type OnlyFor = (&'static str, &'static str, fn(ModelKind) -> bool);

/// Keys that only some models read, and which.
const ONLY_FOR: [OnlyFor; 5] = [
    (
        "t1.",
        "the vertex models (the SPV's neighbours follow its Voronoi tessellation)",
        ModelKind::is_vertex,
    ),
    (
        "run.fold_grace",
        "the vertex models (a Voronoi cell cannot fold)",
        ModelKind::is_vertex,
    ),
    (
        "run.untangle",
        "the vertex models (a Voronoi cell cannot fold)",
        ModelKind::is_vertex,
    ),
    (
        "model.motility",
        "the vertex models (the SPV's centres move themselves)",
        ModelKind::is_vertex,
    ),
    (
        "cycling.division_distance",
        "the SPV (a vertex cell divides along an edge pair)",
        spv,
    ),
];

fn spv(k: ModelKind) -> bool {
    k == ModelKind::Spv
}

/// Dotted keys written in `table`.
fn keys(table: &toml::Table, prefix: &str, out: &mut Vec<String>) {
    for (k, v) in table {
        let key = format!("{prefix}{k}");
        match v.as_table() {
            Some(t) => keys(t, &format!("{key}."), out),
            None => out.push(key),
        }
    }
}

impl Scene {
    /// What `text` with `overrides` (the source of this scene) sets that
    /// this scene will not use, or not as written: keys of another model
    /// (`t1.*` in the SPV, `model.dr` in the TVM), and a largest lag the
    /// run cannot reach. One line each.
    pub fn warnings(&self, text: &str, overrides: &[String]) -> Vec<String> {
        let mut table: toml::Table = text.parse().unwrap_or_default();
        for o in overrides {
            let _ = apply_override(&mut table, o);
        }
        let mut written = Vec::new();
        keys(&table, "", &mut written);
        let kind = self.model.kind;
        let mut out = Vec::new();
        // One line per reason, naming every key it covers.
        let mut idle: Vec<(&str, Vec<String>)> = Vec::new();
        for key in &written {
            if let Some((_, who, _)) = ONLY_FOR
                .iter()
                .find(|(k, _, applies)| key.starts_with(k) && !applies(kind))
            {
                match idle.iter_mut().find(|(w, _)| w == who) {
                    Some((_, keys)) => keys.push(format!("`{key}`")),
                    None => idle.push((who, vec![format!("`{key}`")])),
                }
            }
        }
        for (who, keys) in idle {
            out.push(format!(
                "{} {} nothing in a {} run: read by {who}",
                keys.join(", "),
                if keys.len() == 1 { "does" } else { "do" },
                kind.name()
            ));
        }
        for key in &written {
            if kind == ModelKind::Tvm && key == "model.dr" {
                out.push(
                    "`model.dr` does nothing in a tvm run: the thermal vertex model has no \
                     polarities"
                        .into(),
                );
            }
        }
        if let Some(d) = &self.observe.dynamics {
            if d.max_lag >= self.run.duration {
                out.push(format!(
                    "observe.dynamics.max_lag = {} is not below run.duration = {}: lags are \
                     measured up to the run's length only (tissue accuracy refuses such a lag)",
                    d.max_lag, self.run.duration
                ));
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::DEFAULT_SCENE;

    #[test]
    fn settings_that_do_nothing_are_named() {
        let o = ["model.kind=spv".to_string(), "run.duration=50".into()];
        let s = Scene::from_text(DEFAULT_SCENE, "test", &o).unwrap();
        let w = s.warnings(DEFAULT_SCENE, &o);
        assert!(
            w.iter()
                .any(|l| l.starts_with("`t1.interval`, `t1.lambda`, `t1.threshold` do nothing in a spv run: read by the vertex models")),
            "{w:?}"
        );
        assert!(
            w.iter()
                .any(|l| l.starts_with("`model.motility` does nothing")),
            "{w:?}"
        );
        assert!(
            w.iter()
                .any(|l| l.starts_with("observe.dynamics.max_lag = 6000 is not below")),
            "{w:?}"
        );
        let plain = Scene::from_text(DEFAULT_SCENE, "test", &[]).unwrap();
        assert!(plain.warnings(DEFAULT_SCENE, &[]).is_empty());
    }
}
