//! `success.svg`: success rate per group as bars with Wilson 95 % whiskers.

use std::fmt::Write as _;

use super::summary::Summary;

/// Renders the bar chart of a summary as a standalone SVG document.
pub fn success_svg(summary: &Summary) -> String {
    let groups = &summary.groups;
    let (w, h) = (120.0 + 90.0 * groups.len().max(1) as f64, 360.0);
    let (left, right, top, bottom) = (60.0, 20.0, 40.0, 60.0);
    let plot_h = h - top - bottom;
    let bar_w = (w - left - right) / groups.len().max(1) as f64;
    let y = |rate: f64| top + plot_h * (1.0 - rate);
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w:.0}" height="{h:.0}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(
        s,
        r#"<text x="{:.0}" y="20" text-anchor="middle" font-size="14">{}: {}/{} = {:.1} % (grounding {}, grasps {})</text>"#,
        w / 2.0,
        escape(&summary.scenario),
        summary.successes,
        summary.trials,
        100.0 * summary.success_rate,
        summary.grounding,
        summary.grasps
    );
    for k in 0..=4 {
        let r = k as f64 / 4.0;
        let _ = writeln!(
            s,
            r##"<line x1="{left}" x2="{:.0}" y1="{:.1}" y2="{:.1}" stroke="#ddd"/>"##,
            w - right,
            y(r),
            y(r)
        );
        let _ = writeln!(
            s,
            r#"<text x="{:.0}" y="{:.1}" text-anchor="end">{:.0} %</text>"#,
            left - 6.0,
            y(r) + 4.0,
            100.0 * r
        );
    }
    for (i, g) in groups.iter().enumerate() {
        let x0 = left + bar_w * i as f64 + bar_w * 0.2;
        let bw = bar_w * 0.6;
        let _ = writeln!(
            s,
            r##"<rect x="{x0:.1}" y="{:.1}" width="{bw:.1}" height="{:.1}" fill="#4c78a8"/>"##,
            y(g.success_rate),
            plot_h * g.success_rate
        );
        let cx = x0 + bw / 2.0;
        let [lo, hi] = g.wilson95;
        let _ = writeln!(
            s,
            r##"<line x1="{cx:.1}" x2="{cx:.1}" y1="{:.1}" y2="{:.1}" stroke="#222" stroke-width="1.5"/>"##,
            y(lo),
            y(hi)
        );
        for r in [lo, hi] {
            let _ = writeln!(
                s,
                r##"<line x1="{:.1}" x2="{:.1}" y1="{:.1}" y2="{:.1}" stroke="#222" stroke-width="1.5"/>"##,
                cx - 8.0,
                cx + 8.0,
                y(r),
                y(r)
            );
        }
        let _ = writeln!(
            s,
            r#"<text x="{cx:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
            h - bottom + 18.0,
            escape(&g.name)
        );
        let _ = writeln!(
            s,
            r#"<text x="{cx:.1}" y="{:.1}" text-anchor="middle">{}/{}</text>"#,
            h - bottom + 34.0,
            g.successes,
            g.trials
        );
    }
    s.push_str("</svg>\n");
    s
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}
