//! `cargo bench --bench render`: the sensor benchmarks of `graspbench bench render`, printed as
//! a Markdown table. `-- --runs N` sets the timed runs (default 41); `-- --out DIR` also writes
//! the peer scene's frames (with and without the arm, 640x480) for looking at.

use std::path::PathBuf;

use graspbench::sensor::{Renderer, bench, write_frame_dir};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let value = |flag: &str| args.iter().position(|a| a == flag).and_then(|i| args.get(i + 1)).cloned();
    let runs = value("--runs").map(|v| v.parse()).transpose()?.unwrap_or(41);
    if let Some(out) = value("--out") {
        for with_arm in [false, true] {
            let camera = bench::peer_camera(640, 480);
            let frame = Renderer::new().render(&bench::peer_scene(with_arm), &camera);
            let dir = PathBuf::from(&out).join(if with_arm { "peer_arm" } else { "peer_objects" });
            write_frame_dir(&dir, &frame, &camera)?;
            println!("wrote {}", dir.display());
        }
    }
    let rows = bench::render_suite(runs);
    print!("{}", bench::markdown_table(&rows));
    Ok(())
}
