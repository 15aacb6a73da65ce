//! One benchmark row: medians over repeated runs after warm-up runs.

use std::time::Instant;

use serde::Serialize;

/// Timing of one benchmark row.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BenchRow {
    /// What was timed.
    pub name: String,
    /// Image width (0 where no image is involved).
    pub width: u32,
    /// Image height (0 where no image is involved).
    pub height: u32,
    /// Triangles in the scene (0 where not relevant).
    pub triangles: usize,
    /// Timed runs (after the warm-up runs).
    pub runs: usize,
    /// Median milliseconds per run.
    pub median_ms: f64,
    /// Fastest run, milliseconds.
    pub min_ms: f64,
    /// Slowest run, milliseconds.
    pub max_ms: f64,
    /// rayon threads available.
    pub threads: usize,
}

impl BenchRow {
    /// A row from the milliseconds of each timed run.
    pub fn from_samples(name: impl Into<String>, width: u32, height: u32, triangles: usize, mut ms: Vec<f64>) -> Self {
        ms.sort_by(f64::total_cmp);
        let n = ms.len();
        let median_ms = if n == 0 {
            0.0
        } else if n % 2 == 1 {
            ms[n / 2]
        } else {
            0.5 * (ms[n / 2 - 1] + ms[n / 2])
        };
        BenchRow {
            name: name.into(),
            width,
            height,
            triangles,
            runs: n,
            median_ms,
            min_ms: ms.first().copied().unwrap_or(0.0),
            max_ms: ms.last().copied().unwrap_or(0.0),
            threads: rayon::current_num_threads(),
        }
    }
}

/// Times `f`, `warmup` untimed and `runs` timed times; returns the milliseconds of each timed
/// run.
pub fn time_runs(warmup: usize, runs: usize, mut f: impl FnMut()) -> Vec<f64> {
    time_with_setup(warmup, runs, || (), |()| f())
}

/// Runs `setup` then times `body` on its output, `warmup` untimed and `runs` timed times;
/// returns the milliseconds of each timed run (the setup is not timed).
pub fn time_with_setup<S, T>(
    warmup: usize,
    runs: usize,
    mut setup: impl FnMut() -> S,
    mut body: impl FnMut(S) -> T,
) -> Vec<f64> {
    for _ in 0..warmup {
        std::hint::black_box(body(setup()));
    }
    (0..runs)
        .map(|_| {
            let s = setup();
            let t = Instant::now();
            std::hint::black_box(body(s));
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect()
}

/// The rows as a Markdown table.
pub fn markdown_table(rows: &[BenchRow]) -> String {
    let mut s = String::from(
        "| what | size | triangles | median ms | min ms | max ms | runs | threads |\n|---|---|---:|---:|---:|---:|---:|---:|\n",
    );
    for r in rows {
        let size = if r.width > 0 { format!("{}x{}", r.width, r.height) } else { "-".into() };
        s.push_str(&format!(
            "| {} | {} | {} | {:.2} | {:.2} | {:.2} | {} | {} |\n",
            r.name, size, r.triangles, r.median_ms, r.min_ms, r.max_ms, r.runs, r.threads
        ));
    }
    s
}
