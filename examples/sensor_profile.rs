//! Profiling helper: renders the peer scene under variants, interleaved, and prints the best
//! and the median per-frame time of each (the machine is shared: compare mins).
use graspbench::geometry::Texture;
use graspbench::sensor::{Frame, RenderScene, Renderer, bench};
fn variant(with_arm: bool, v: &str) -> RenderScene {
    let mut scene = bench::peer_scene(with_arm);
    if v.contains("noshadow") {
        scene.lighting.shadows = false;
    }
    if v.contains("plain") {
        for i in &mut scene.items {
            i.material.texture = Texture::Plain;
        }
    }
    if v.contains("nospec") {
        for i in &mut scene.items {
            i.material.specular = 0.0;
        }
    }
    scene
}
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let with_arm = args.iter().any(|a| a == "arm");
    let w: u32 = args.iter().find_map(|a| a.strip_prefix("w=").and_then(|v| v.parse().ok())).unwrap_or(640);
    let variants: Vec<&str> =
        args[1..].iter().filter(|a| *a != "arm" && !a.starts_with("w=")).map(|s| s.as_str()).collect();
    let variants = if variants.is_empty() { vec!["full"] } else { variants };
    let camera = bench::peer_camera(w, w * 3 / 4);
    let scenes: Vec<RenderScene> = variants.iter().map(|v| variant(with_arm, v)).collect();
    let mut r = Renderer::new();
    let mut f = Frame::new(w, w * 3 / 4);
    let mut times: Vec<Vec<f64>> = vec![Vec::new(); variants.len()];
    for _round in 0..15 {
        for (k, s) in scenes.iter().enumerate() {
            r.render_into(s, &camera, &mut f);
            for _ in 0..4 {
                let t = std::time::Instant::now();
                r.render_into(s, &camera, &mut f);
                times[k].push(t.elapsed().as_secs_f64() * 1e3);
            }
        }
    }
    for (k, v) in variants.iter().enumerate() {
        let mut t = times[k].clone();
        t.sort_by(f64::total_cmp);
        println!(
            "{v:>24}: min {:.2} ms, median {:.2} ms ({} tris, drawn {})",
            t[0],
            t[t.len() / 2],
            scenes[k].triangle_count(),
            r.stats().drawn
        );
    }
}
