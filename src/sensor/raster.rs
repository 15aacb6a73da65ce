//! Triangle setup and scan conversion: fixed-point edge functions with a top-left fill rule.
//!
//! Vertices are snapped to 1/256 pixel and the edge functions are evaluated exactly in `i64`,
//! so two triangles that share an edge cover each pixel centre on it exactly once: a closed
//! mesh leaves no holes (a hole would be a pixel with no depth). Pixel centres are at integer
//! coordinates. Each triangle carries a plane for one attribute that is linear in screen space:
//! `1/z` for the perspective camera, `-depth` for the orthographic shadow map; larger is nearer.

use crate::math::{Mat3, Vec3};

/// Sub-pixel bits of snapped vertex coordinates.
const SUB_BITS: u32 = 8;
const SUB: i64 = 1 << SUB_BITS;
/// Vertices must stay within this many pixels of the target; beyond it triangles are clipped.
/// With 8 sub-pixel bits, coordinates stay below 2^27 and edge functions below 2^56.
pub(crate) const GUARD_PX: f32 = (1 << 19) as f32;
/// Triangles wider than this use exact per-row spans instead of testing every pixel of the box.
const SPAN_MIN_WIDTH: i32 = 24;
/// The id of "no triangle".
pub(crate) const NO_ID: u32 = u32::MAX;
/// Triangle ids pack the item index above this many bits and the triangle index below.
pub(crate) const TRI_BITS: u32 = 20;
/// The most triangles one mesh may have.
pub(crate) const MAX_TRIANGLES_PER_MESH: usize = 1 << TRI_BITS;
/// The most items one scene may have.
pub(crate) const MAX_ITEMS: usize = 1 << (32 - TRI_BITS);

/// Which faces a pass draws. A face is front-facing when its outward normal points toward the
/// viewer (for the light's view: toward the light).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Facing {
    Front,
    Back,
    Both,
}

/// A vertex after projection: snapped position and the attribute.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct ScreenVertex {
    pub(crate) sx: f32,
    pub(crate) sy: f32,
    pub(crate) attr: f32,
    pub(crate) fx: i64,
    pub(crate) fy: i64,
}

impl ScreenVertex {
    pub(crate) fn new(sx: f32, sy: f32, attr: f32) -> Self {
        // Round half away from zero in f64 (exact here), without the library call that
        // `f32::round` is on baseline x86-64.
        let snap = |v: f32| {
            let v = v as f64 * SUB as f64;
            (v + 0.5f64.copysign(v)) as i64
        };
        Self { sx, sy, attr, fx: snap(sx), fy: snap(sy) }
    }
}

/// A triangle ready to scan: edge functions `a*X + b*Y + c >= 0` inside (X, Y integer pixels),
/// a clamped pixel box and the attribute plane `attr = z0 + za*(X - x0) + zb*(Y - y0)`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ScreenTri {
    a: [i64; 3],
    b: [i64; 3],
    c: [i64; 3],
    pub(crate) x0: i32,
    pub(crate) x1: i32,
    pub(crate) y0: i32,
    pub(crate) y1: i32,
    z0: f32,
    za: f32,
    zb: f32,
    pub(crate) id: u32,
}

/// Sets up a triangle for a `width` x `height` target, or `None` when it is culled, degenerate
/// or covers no pixel centre's box.
pub(crate) fn setup(v: [&ScreenVertex; 3], id: u32, facing: Facing, width: u32, height: u32) -> Option<ScreenTri> {
    let [p0, mut p1, mut p2] = v;
    let area = (p1.fx - p0.fx) * (p2.fy - p0.fy) - (p1.fy - p0.fy) * (p2.fx - p0.fx);
    if area == 0 {
        return None;
    }
    // Negative area = front-facing (see `project`): orient every drawn triangle to positive area.
    let front = area < 0;
    match facing {
        Facing::Front if !front => return None,
        Facing::Back if front => return None,
        _ => {}
    }
    if front {
        std::mem::swap(&mut p1, &mut p2);
    }
    let min_fx = p0.fx.min(p1.fx).min(p2.fx);
    let max_fx = p0.fx.max(p1.fx).max(p2.fx);
    let min_fy = p0.fy.min(p1.fy).min(p2.fy);
    let max_fy = p0.fy.max(p1.fy).max(p2.fy);
    let x0 = ceil_div(min_fx, SUB).max(0);
    let x1 = max_fx.div_euclid(SUB).min(width as i64 - 1);
    let y0 = ceil_div(min_fy, SUB).max(0);
    let y1 = max_fy.div_euclid(SUB).min(height as i64 - 1);
    if x0 > x1 || y0 > y1 {
        return None;
    }
    let mut a = [0i64; 3];
    let mut b = [0i64; 3];
    let mut c = [0i64; 3];
    for (k, (s, e)) in [(p0, p1), (p1, p2), (p2, p0)].into_iter().enumerate() {
        let dx = e.fx - s.fx;
        let dy = e.fy - s.fy;
        a[k] = -dy * SUB;
        b[k] = dx * SUB;
        // Top-left rule: a pixel centre exactly on an edge belongs to the triangle for which
        // the edge is "top-left"; the neighbour sees the edge reversed, so exactly one owns it.
        let top_left = dy < 0 || (dy == 0 && dx > 0);
        c[k] = dy * s.fx - dx * s.fy - if top_left { 0 } else { 1 };
    }
    // Attribute plane from the unsnapped positions (sub-pixel accurate depth), relative to (x0, y0).
    let (d1x, d1y) = (p1.sx as f64 - p0.sx as f64, p1.sy as f64 - p0.sy as f64);
    let (d2x, d2y) = (p2.sx as f64 - p0.sx as f64, p2.sy as f64 - p0.sy as f64);
    let det = d1x * d2y - d1y * d2x;
    let (za, zb) = if det.abs() > 1e-12 {
        let (g1, g2) = (p1.attr as f64 - p0.attr as f64, p2.attr as f64 - p0.attr as f64);
        ((g1 * d2y - g2 * d1y) / det, (g2 * d1x - g1 * d2x) / det)
    } else {
        (0.0, 0.0)
    };
    let z0 = p0.attr as f64 + za * (x0 as f64 - p0.sx as f64) + zb * (y0 as f64 - p0.sy as f64);
    Some(ScreenTri {
        a,
        b,
        c,
        x0: x0 as i32,
        x1: x1 as i32,
        y0: y0 as i32,
        y1: y1 as i32,
        z0: z0 as f32,
        za: za as f32,
        zb: zb as f32,
        id,
    })
}

fn ceil_div(n: i64, d: i64) -> i64 {
    -((-n).div_euclid(d))
}

/// Where scan conversion puts its fragments.
pub(crate) trait Sink {
    /// One covered pixel with attribute `z`.
    fn pixel(&mut self, x: i32, y: i32, z: f32);

    /// Covered pixels `lo..=hi` of row `y`; the attribute at pixel `x` is
    /// `z_row + za * (x - x0) as f32`, the same value [`Sink::pixel`] would get.
    #[inline(always)]
    fn span(&mut self, y: i32, lo: i32, hi: i32, x0: i32, z_row: f32, za: f32) {
        for x in lo..=hi {
            self.pixel(x, y, z_row + za * (x - x0) as f32);
        }
    }

    /// Pixels `lo..=hi` of row `y` where `edges` cover them (see [`RowEdges`]), with the
    /// attribute as in [`Sink::span`].
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn edge_span(&mut self, y: i32, lo: i32, hi: i32, x0: i32, z_row: f32, za: f32, edges: RowEdges) {
        edge_span_by_pixels(self, y, lo, hi, x0, z_row, za, edges);
    }
}

/// The per-pixel coverage test of a narrow triangle along one row, in `i32`: pixel `lo + k` is
/// covered when `e[j] + a[j] * k >= 0` for the three edges `j`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct RowEdges {
    pub(crate) e: [i32; 3],
    pub(crate) a: [i32; 3],
}

impl RowEdges {
    /// Edge function `j` at pixel `lo + k` (negative outside).
    #[inline(always)]
    pub(crate) fn value(&self, j: usize, k: i32) -> i32 {
        self.e[j].wrapping_add(self.a[j].wrapping_mul(k))
    }

    #[inline(always)]
    pub(crate) fn covers(&self, k: i32) -> bool {
        (self.value(0, k) | self.value(1, k) | self.value(2, k)) >= 0
    }
}

/// The edge-tested row loop that [`Sink::edge_span`] defaults to.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn edge_span_by_pixels<S: Sink + ?Sized>(
    sink: &mut S,
    y: i32,
    lo: i32,
    hi: i32,
    x0: i32,
    z_row: f32,
    za: f32,
    edges: RowEdges,
) {
    for x in lo..=hi {
        if edges.covers(x - lo) {
            sink.pixel(x, y, z_row + za * (x - x0) as f32);
        }
    }
}

impl<F: FnMut(i32, i32, f32)> Sink for F {
    #[inline(always)]
    fn pixel(&mut self, x: i32, y: i32, z: f32) {
        self(x, y, z)
    }
}

/// Sends every covered pixel centre with `row_lo <= y <= row_hi` to `sink`.
#[inline(always)]
pub(crate) fn scan(t: &ScreenTri, row_lo: i32, row_hi: i32, sink: &mut impl Sink) {
    let ys = t.y0.max(row_lo);
    let ye = t.y1.min(row_hi);
    let (x0, x1) = (t.x0 as i64, t.x1 as i64);
    if t.x1 - t.x0 >= SPAN_MIN_WIDTH {
        for y in ys..=ye {
            // The exact covered span of this row from the three half-planes.
            let (mut lo, mut hi) = (x0, x1);
            for k in 0..3 {
                let r = t.b[k] * y as i64 + t.c[k];
                let a = t.a[k];
                if a > 0 {
                    lo = lo.max(-(r.div_euclid(a)));
                } else if a < 0 {
                    hi = hi.min(r.div_euclid(-a));
                } else if r < 0 {
                    hi = lo - 1;
                }
            }
            if lo <= hi {
                let zrow = t.z0 + t.zb * (y - t.y0) as f32;
                sink.span(y, lo as i32, hi as i32, t.x0, zrow, t.za);
            }
        }
    } else {
        // A narrow triangle: per-pixel edge tests. The edge functions are linear, so over the
        // box they lie between their values at its corners; when those fit in i32 with room,
        // every value does, and the rows are tested in (vectorisable) i32 with wrapping
        // arithmetic (exact, since every true value fits).
        const LIMIT: i64 = 1 << 30;
        let (ys64, ye64) = (ys as i64, ye as i64);
        let fits = ys <= ye
            && (0..3).all(|k| {
                [(x0, ys64), (x1, ys64), (x0, ye64), (x1, ye64)]
                    .iter()
                    .all(|&(x, y)| (t.a[k] * x + t.b[k] * y + t.c[k]).abs() < LIMIT)
            });
        if fits {
            let mut edges = RowEdges {
                e: [0, 1, 2].map(|k| (t.a[k] * x0 + t.b[k] * ys64 + t.c[k]) as i32),
                a: t.a.map(|a| a as i32),
            };
            let b = t.b.map(|b| b as i32);
            for y in ys..=ye {
                let zrow = t.z0 + t.zb * (y - t.y0) as f32;
                sink.edge_span(y, t.x0, t.x1, t.x0, zrow, t.za, edges);
                for (e, b) in edges.e.iter_mut().zip(b) {
                    *e = e.wrapping_add(b);
                }
            }
            return;
        }
        for y in ys..=ye {
            let yy = y as i64;
            let mut e0 = t.a[0] * x0 + t.b[0] * yy + t.c[0];
            let mut e1 = t.a[1] * x0 + t.b[1] * yy + t.c[1];
            let mut e2 = t.a[2] * x0 + t.b[2] * yy + t.c[2];
            let zrow = t.z0 + t.zb * (y - t.y0) as f32;
            for x in x0..=x1 {
                if (e0 | e1 | e2) >= 0 {
                    sink.pixel(x as i32, y, zrow + t.za * (x - x0) as f32);
                }
                e0 += t.a[0];
                e1 += t.a[1];
                e2 += t.a[2];
            }
        }
    }
}

/// `floor(x)` as an integer for |x| < 2^22, with float operations and a bit cast only: no
/// library call (which `f32::floor` is on baseline x86-64) and no saturating float-to-int cast
/// (which keeps loops from vectorising). Adding 1.5 * 2^23 leaves the nearest integer in the
/// low mantissa bits. Outside that range (or for NaN) the value is meaningless but fixed.
#[inline(always)]
pub(crate) fn fast_floor(x: f32) -> i32 {
    const C: f32 = 12_582_912.0;
    let nearest = (x + C) - C;
    let floor = nearest - if nearest > x { 1.0 } else { 0.0 };
    ((floor + C).to_bits() as i32).wrapping_sub(0x4B40_0000)
}

/// An affine map `m * p + t` (a pose or a projection's linear part), kept as a matrix for speed.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Affine {
    pub(crate) m: Mat3,
    pub(crate) t: Vec3,
}

impl Affine {
    pub(crate) fn from_pose(pose: &crate::math::Pose3) -> Self {
        Self { m: Mat3::from_quat(pose.rotation), t: pose.translation }
    }

    #[inline(always)]
    pub(crate) fn apply(&self, p: Vec3) -> Vec3 {
        self.m * p + self.t
    }

    /// `self` after `other`: `self.apply(other.apply(p))`.
    pub(crate) fn then(&self, other: &Affine) -> Affine {
        Affine { m: self.m * other.m, t: self.m * other.t + self.t }
    }
}

/// A homogeneous clip plane `n . p + d >= 0` (inside).
#[derive(Clone, Copy, Debug)]
pub(crate) struct ClipPlane {
    pub(crate) n: Vec3,
    pub(crate) d: f32,
}

impl ClipPlane {
    #[inline(always)]
    pub(crate) fn eval(&self, p: Vec3) -> f32 {
        self.n.dot(p) + self.d
    }
}

/// Clips a convex polygon (in place, through a scratch buffer) against planes
/// (Sutherland-Hodgman). Returns the number of vertices left in `poly`.
pub(crate) fn clip_polygon(poly: &mut Vec<Vec3>, scratch: &mut Vec<Vec3>, planes: &[ClipPlane]) -> usize {
    for plane in planes {
        if poly.is_empty() {
            break;
        }
        scratch.clear();
        let n = poly.len();
        for i in 0..n {
            let a = poly[i];
            let b = poly[(i + 1) % n];
            let (da, db) = (plane.eval(a), plane.eval(b));
            if da >= 0.0 {
                scratch.push(a);
            }
            if (da >= 0.0) != (db >= 0.0) {
                let t = da / (da - db);
                scratch.push(a + (b - a) * t);
            }
        }
        std::mem::swap(poly, scratch);
    }
    poly.len()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn count_coverage(tris: &[[(f32, f32); 3]], w: u32, h: u32) -> Vec<u32> {
        let mut count = vec![0u32; (w * h) as usize];
        for (i, t) in tris.iter().enumerate() {
            let v = t.map(|(x, y)| ScreenVertex::new(x, y, 1.0));
            if let Some(st) = setup([&v[0], &v[1], &v[2]], i as u32, Facing::Both, w, h) {
                scan(&st, 0, h as i32 - 1, &mut |x: i32, y: i32, _: f32| {
                    count[(y as u32 * w + x as u32) as usize] += 1
                });
            }
        }
        count
    }

    #[test]
    fn a_fan_covers_each_pixel_once() {
        // A fan of 37 thin triangles around an off-grid centre, vertices on pixel centres and
        // between them, covering a square exactly: every inner pixel is hit once.
        let (w, h) = (64u32, 64u32);
        let centre = (31.3, 30.0);
        let mut ring = Vec::new();
        let n = 37;
        for i in 0..n {
            let t = i as f32 / n as f32 * std::f32::consts::TAU;
            ring.push((centre.0 + 25.0 * t.cos(), centre.1 + 25.0 * t.sin()));
        }
        // Snap some ring vertices to exact pixel centres to exercise the tie rule.
        ring[3] = (ring[3].0.round(), ring[3].1.round());
        ring[10] = (ring[10].0.round(), ring[10].1.round());
        let tris: Vec<_> = (0..n).map(|i| [centre, ring[i], ring[(i + 1) % n]]).collect();
        let count = count_coverage(&tris, w, h);
        let r_in = 25.0 * (std::f32::consts::PI / n as f32).cos() - 1.5;
        for y in 0..h {
            for x in 0..w {
                let d = ((x as f32 - centre.0).powi(2) + (y as f32 - centre.1).powi(2)).sqrt();
                let c = count[(y * w + x) as usize];
                if d < r_in {
                    assert_eq!(c, 1, "pixel ({x}, {y}) covered {c} times");
                }
                assert!(c <= 1);
            }
        }
    }

    #[test]
    fn shared_edges_through_pixel_centres_are_owned_once() {
        // A grid of squares split into triangles, edges exactly on pixel centres.
        let (w, h) = (32u32, 32u32);
        let mut tris = Vec::new();
        for j in 0..4 {
            for i in 0..4 {
                let (x0, y0, x1, y1) =
                    (4.0 + 6.0 * i as f32, 4.0 + 6.0 * j as f32, 10.0 + 6.0 * i as f32, 10.0 + 6.0 * j as f32);
                tris.push([(x0, y0), (x1, y0), (x1, y1)]);
                tris.push([(x0, y0), (x1, y1), (x0, y1)]);
            }
        }
        let count = count_coverage(&tris, w, h);
        // The union is the square [4, 28]^2 with 25 x 25 pixel centres on or in it; a half-open
        // fill rule owns 24 x 24 of them, each once, whichever two sides it leaves out.
        for y in 0..h {
            for x in 0..w {
                let c = count[(y * w + x) as usize];
                assert!(c <= 1, "pixel ({x}, {y}) covered {c} times");
                if (5..28).contains(&x) && (5..28).contains(&y) {
                    assert_eq!(c, 1, "pixel ({x}, {y})");
                }
            }
        }
        assert_eq!(count.iter().sum::<u32>(), 24 * 24);
    }

    #[test]
    fn wide_spans_match_per_pixel_tests() {
        let (w, h) = (200u32, 120u32);
        let v = [
            ScreenVertex::new(-30.2, 10.7, 1.0),
            ScreenVertex::new(190.4, 3.1, 2.0),
            ScreenVertex::new(60.9, 118.3, 3.0),
        ];
        let wide = setup([&v[0], &v[1], &v[2]], 0, Facing::Both, w, h).unwrap();
        let mut a = Vec::new();
        scan(&wide, 0, h as i32 - 1, &mut |x: i32, y: i32, z: f32| a.push((x, y, z)));
        // The same triangle through the per-pixel path: cut the box into narrow strips.
        let mut b = Vec::new();
        for y in 0..h as i32 {
            for x in 0..w as i32 {
                let inside = (0..3).all(|k| wide.a[k] * x as i64 + wide.b[k] * y as i64 + wide.c[k] >= 0);
                if inside && x >= wide.x0 && x <= wide.x1 && y >= wide.y0 && y <= wide.y1 {
                    b.push((x, y));
                }
            }
        }
        assert_eq!(a.len(), b.len());
        assert!(a.iter().zip(&b).all(|(p, q)| p.0 == q.0 && p.1 == q.1));
        // The attribute plane interpolates the corners.
        let (x, y, z) = a
            .iter()
            .copied()
            .min_by(|p, q| {
                let dp = (p.0 as f32 - 60.9).abs() + (p.1 as f32 - 118.3).abs();
                let dq = (q.0 as f32 - 60.9).abs() + (q.1 as f32 - 118.3).abs();
                dp.total_cmp(&dq)
            })
            .unwrap();
        assert!((z - 3.0).abs() < 0.05, "{x} {y} {z}");
    }

    #[test]
    fn fast_floor_is_floor() {
        for x in [-3.5f32, -3.0, -2.9999, -0.5, -1e-7, 0.0, 1e-7, 0.5, 0.9999999, 1.0, 2.5, 3.5, 1e6 + 0.25, -4e6 - 0.5]
        {
            assert_eq!(fast_floor(x), x.floor() as i32, "{x}");
        }
    }

    #[test]
    fn polygon_clipping_keeps_the_inside() {
        let mut poly = vec![Vec3::new(0.0, 0.0, -1.0), Vec3::new(1.0, 0.0, 1.0), Vec3::new(0.0, 1.0, 1.0)];
        let mut scratch = Vec::new();
        let n = clip_polygon(&mut poly, &mut scratch, &[ClipPlane { n: Vec3::Z, d: 0.0 }]);
        assert_eq!(n, 4);
        assert!(poly.iter().all(|p| p.z >= -1e-6));
    }
}
