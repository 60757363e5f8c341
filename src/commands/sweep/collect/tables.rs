//! `table.csv` and `points.csv`: their columns declared once, and the
//! writer driven by the declaration.

use super::rows::{opt, PointRow, RunRow};
use crate::stats::MeanSe;

/// A column of a CSV table: its header and its cell of a row (a header
/// with a comma names two cells, written together).
pub(super) struct Column<R> {
    header: &'static str,
    cell: fn(&R) -> String,
}

/// A row of a table that starts with the sweep's axis values.
pub(super) trait Row {
    /// The axis values as written in the sweep.
    fn axis_values(&self) -> &[String];
}

impl Row for RunRow {
    fn axis_values(&self) -> &[String] {
        &self.values
    }
}

impl Row for PointRow {
    fn axis_values(&self) -> &[String] {
        &self.values
    }
}

/// `table.csv`'s columns before the axes.
pub(super) const RUN_LEAD: &[Column<RunRow>] = &[
    Column {
        header: "index",
        cell: |r| r.index.to_string(),
    },
    Column {
        header: "name",
        cell: |r| r.name.clone(),
    },
];

/// `table.csv`'s columns after the axes.
pub(super) const RUN_COLUMNS: &[Column<RunRow>] = &[
    Column {
        header: "replica",
        cell: |r| r.replica.to_string(),
    },
    Column {
        header: "seed",
        cell: |r| r.seed.to_string(),
    },
    Column {
        header: "status",
        cell: |r| r.status.clone(),
    },
    Column {
        header: "tau_alpha",
        cell: |r| opt(r.tau_alpha),
    },
    Column {
        header: "tau_alpha_raw",
        cell: |r| opt(r.tau_alpha_raw),
    },
    Column {
        header: "tau_alpha_lower_bound",
        cell: |r| opt(r.tau_alpha_lower_bound),
    },
    Column {
        header: "diffusion",
        cell: |r| opt(r.diffusion),
    },
    Column {
        header: "long_time_alpha",
        cell: |r| opt(r.long_time_alpha),
    },
    Column {
        header: "subdiffusive",
        cell: |r| opt(r.subdiffusive),
    },
    Column {
        header: "tau_alpha_d",
        cell: |r| opt(r.tau_alpha_d),
    },
    Column {
        header: "mean_shape_index",
        cell: |r| opt(r.mean_shape_index),
    },
    Column {
        header: "t1_rate",
        cell: |r| opt(r.t1_rate),
    },
    Column {
        header: "events_per_cell",
        cell: |r| opt(r.events_per_cell),
    },
    Column {
        header: "stationarity",
        cell: |r| r.stationarity.clone().unwrap_or_default(),
    },
    Column {
        header: "wall_seconds",
        cell: |r| opt(r.wall_seconds),
    },
    Column {
        header: "error",
        cell: |r| r.error.as_deref().unwrap_or("").replace([',', '\n'], ";"),
    },
];

/// `mean,se`, or two empty cells; the standard error is empty below two
/// replicas (one value has none).
pub(super) fn mean_se_cells(x: &Option<MeanSe>) -> String {
    match x {
        None => ",".to_string(),
        Some(m) if m.n < 2 => format!("{},", m.mean),
        Some(m) => format!("{},{}", m.mean, m.se),
    }
}

/// `points.csv`'s columns after the axes.
pub(super) const POINT_COLUMNS: &[Column<PointRow>] = &[
    Column {
        header: "replicas",
        cell: |q| q.replicas.to_string(),
    },
    Column {
        header: "complete",
        cell: |q| q.complete.to_string(),
    },
    Column {
        header: "resolved",
        cell: |q| q.resolved.to_string(),
    },
    Column {
        header: "tau_alpha_mean,tau_alpha_se",
        cell: |q| mean_se_cells(&q.tau_alpha),
    },
    Column {
        header: "tau_alpha_lower_bound",
        cell: |q| opt(q.tau_alpha_lower_bound),
    },
    Column {
        header: "diffusion_mean,diffusion_se",
        cell: |q| mean_se_cells(&q.diffusion),
    },
    Column {
        header: "long_time_alpha_mean,long_time_alpha_se",
        cell: |q| mean_se_cells(&q.long_time_alpha),
    },
    Column {
        header: "mean_shape_index_mean,mean_shape_index_se",
        cell: |q| mean_se_cells(&q.mean_shape_index),
    },
    Column {
        header: "t1_rate_mean,t1_rate_se",
        cell: |q| mean_se_cells(&q.t1_rate),
    },
    Column {
        header: "stationary",
        cell: |q| q.stationary.to_string(),
    },
    Column {
        header: "aging",
        cell: |q| q.aging.to_string(),
    },
];

/// A CSV table: the `lead` columns, one per axis (`keys`), then `columns`,
/// a row each.
pub(super) fn csv<R: Row>(
    keys: &[String],
    lead: &[Column<R>],
    columns: &[Column<R>],
    rows: &[R],
) -> String {
    let header: Vec<&str> = lead
        .iter()
        .map(|c| c.header)
        .chain(keys.iter().map(String::as_str))
        .chain(columns.iter().map(|c| c.header))
        .collect();
    let mut t = header.join(",") + "\n";
    for r in rows {
        let cells: Vec<String> = lead
            .iter()
            .map(|c| (c.cell)(r))
            .chain(r.axis_values().iter().cloned())
            .chain(columns.iter().map(|c| (c.cell)(r)))
            .collect();
        t.push_str(&cells.join(","));
        t.push('\n');
    }
    t
}
