//! Meshes under construction in `f64`: surfaces of revolution, swept tubes, convex hulls, and the
//! rounding onto the OBJ grid that makes the generated files the same bytes on every machine.
//!
//! Why `f64` and the grid: `f32::sin`, `powf` and friends come from the platform's maths
//! library and may differ in the last bit between machines. Computed in `f64`, rounded to
//! micrometres (the 6 decimals of [`write_obj`](crate::geometry::write_obj)) and only then turned
//! into `f32`, a last-bit difference changes a written digit only in the rare case that a value
//! lies within 1e-16 of a rounding boundary. The basic `+ - * / sqrt` are exact IEEE operations
//! everywhere, and Rust never fuses them.

use std::f64::consts::TAU;

use crate::geometry::TriMesh;
use crate::math::{DVec3, Vec3};

/// A triangle mesh in `f64`, outward winding (counter-clockwise seen from outside).
#[derive(Clone, Debug, Default)]
pub(crate) struct MeshBuilder {
    /// Vertex positions in metres.
    pub positions: Vec<DVec3>,
    /// Triangles as indices into `positions`.
    pub triangles: Vec<[u32; 3]>,
}

/// One elliptical cross-section of a swept tube: the ellipse `centre + cos(t) radius_u u +
/// sin(t) radius_v v`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Section {
    /// Centre of the section.
    pub centre: DVec3,
    /// First axis of the ellipse (unit).
    pub u: DVec3,
    /// Second axis of the ellipse (unit).
    pub v: DVec3,
    /// Semi-axis along `u`, metres.
    pub radius_u: f64,
    /// Semi-axis along `v`, metres.
    pub radius_v: f64,
    /// Whether the points sit half a step off the axes (so that `-v` meets a flat facet
    /// between two points instead of a vertex).
    pub staggered: bool,
}

impl Section {
    /// The `k`-th of `n` points around the section, the first on `+u`.
    pub fn point(&self, k: usize, n: usize) -> DVec3 {
        let (s, c) = if self.staggered { unit_angle(2 * k + 1, 2 * n) } else { unit_angle(k, n) };
        self.centre + self.u * (c * self.radius_u) + self.v * (s * self.radius_v)
    }

    /// `n` points around the section.
    pub fn ring(&self, n: usize) -> Vec<DVec3> {
        (0..n).map(|k| self.point(k, n)).collect()
    }
}

/// `(sin, cos)` of the angle `TAU * k / n`, exact at the quarter turns so that rings of a
/// multiple of 4 points reach their extremes exactly.
pub(crate) fn unit_angle(k: usize, n: usize) -> (f64, f64) {
    let k = k % n;
    if (4 * k).is_multiple_of(n) {
        return match 4 * k / n {
            0 => (0.0, 1.0),
            1 => (1.0, 0.0),
            2 => (0.0, -1.0),
            _ => (-1.0, 0.0),
        };
    }
    (TAU * k as f64 / n as f64).sin_cos()
}

impl MeshBuilder {
    /// A surface of revolution about +z from a profile of `[radius, z]` points.
    ///
    /// The profile runs with the solid on its left in the (radius, z) half-plane: out from the
    /// axis along the bottom, up the outside, and back (for a hollow vessel: down the inside to
    /// the axis again). Points with radius 0 are poles; the profile must start and end on the
    /// axis for a closed surface.
    pub fn revolve(profile: &[[f64; 2]], segments: usize) -> Self {
        let seg = segments.max(3);
        let mut b = MeshBuilder::default();
        let mut starts = Vec::with_capacity(profile.len());
        for &[r, z] in profile {
            starts.push(b.positions.len() as u32);
            if r <= 0.0 {
                b.positions.push(DVec3::new(0.0, 0.0, z));
            } else {
                for k in 0..seg {
                    let (s, c) = unit_angle(k, seg);
                    b.positions.push(DVec3::new(r * c, r * s, z));
                }
            }
        }
        for i in 0..profile.len().saturating_sub(1) {
            let (a_pole, b_pole) = (profile[i][0] <= 0.0, profile[i + 1][0] <= 0.0);
            let (a, c) = (starts[i], starts[i + 1]);
            for k in 0..seg as u32 {
                let k1 = (k + 1) % seg as u32;
                match (a_pole, b_pole) {
                    (true, true) => {}
                    (true, false) => b.triangles.push([a, c + k1, c + k]),
                    (false, true) => b.triangles.push([a + k, a + k1, c]),
                    (false, false) => {
                        b.triangles.push([a + k, a + k1, c + k1]);
                        b.triangles.push([a + k, c + k1, c + k]);
                    }
                }
            }
        }
        b
    }

    /// A closed tube through `sections` with `segments` points around each, both ends closed by
    /// flat fans; wound outward whatever the handedness of the sections' axes.
    pub fn sweep(sections: &[Section], segments: usize) -> Self {
        let seg = segments.max(3);
        let mut b = MeshBuilder::default();
        for s in sections {
            b.positions.extend(s.ring(seg));
        }
        let n = seg as u32;
        for i in 0..sections.len().saturating_sub(1) as u32 {
            let (a, c) = (i * n, (i + 1) * n);
            for k in 0..n {
                let k1 = (k + 1) % n;
                b.triangles.push([a + k, a + k1, c + k1]);
                b.triangles.push([a + k, c + k1, c + k]);
            }
        }
        let first = b.positions.len() as u32;
        b.positions.push(sections[0].centre);
        let last = b.positions.len() as u32;
        b.positions.push(sections[sections.len() - 1].centre);
        let end = (sections.len() as u32 - 1) * n;
        for k in 0..n {
            let k1 = (k + 1) % n;
            b.triangles.push([first, k1, k]);
            b.triangles.push([last, end + k, end + k1]);
        }
        b.orient_outward();
        b
    }

    /// A closed surface through stacked rings of equally many points, each end closed by a fan
    /// to a pole; wound outward whatever the rings' direction.
    pub fn stack(start_pole: DVec3, rings: &[Vec<DVec3>], end_pole: DVec3) -> Self {
        let n = rings[0].len() as u32;
        let mut b = MeshBuilder::default();
        b.positions.push(start_pole);
        for ring in rings {
            debug_assert_eq!(ring.len() as u32, n);
            b.positions.extend_from_slice(ring);
        }
        let end = b.positions.len() as u32;
        b.positions.push(end_pole);
        for k in 0..n {
            let k1 = (k + 1) % n;
            b.triangles.push([0, 1 + k1, 1 + k]);
            for i in 0..rings.len() as u32 - 1 {
                let (a, c) = (1 + i * n, 1 + (i + 1) * n);
                b.triangles.push([a + k, a + k1, c + k1]);
                b.triangles.push([a + k, c + k1, c + k]);
            }
            let last = 1 + (rings.len() as u32 - 1) * n;
            b.triangles.push([last + k, last + k1, end]);
        }
        b.orient_outward();
        b
    }

    /// Appends another mesh (its indices shifted).
    pub fn append(&mut self, other: &MeshBuilder) {
        let base = self.positions.len() as u32;
        self.positions.extend_from_slice(&other.positions);
        self.triangles.extend(other.triangles.iter().map(|t| [t[0] + base, t[1] + base, t[2] + base]));
    }

    /// Maps every vertex through `f` (which must keep the orientation, or call
    /// [`orient_outward`](Self::orient_outward) after).
    pub fn map(&mut self, f: impl Fn(DVec3) -> DVec3) {
        for p in &mut self.positions {
            *p = f(*p);
        }
    }

    /// Signed enclosed volume (positive when wound outward).
    pub fn signed_volume(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| self.positions[i as usize]);
                a.dot(b.cross(c))
            })
            .sum::<f64>()
            / 6.0
    }

    /// The centre of mass of the enclosed solid at uniform density.
    pub fn centroid(&self) -> DVec3 {
        let (mut sum, mut volume) = (DVec3::ZERO, 0.0);
        for t in &self.triangles {
            let [a, b, c] = t.map(|i| self.positions[i as usize]);
            let v = a.dot(b.cross(c));
            sum += v * (a + b + c);
            volume += v;
        }
        sum / (4.0 * volume)
    }

    /// Flips every triangle when the mesh encloses a negative volume.
    pub fn orient_outward(&mut self) {
        if self.signed_volume() < 0.0 {
            for t in &mut self.triangles {
                t.swap(1, 2);
            }
        }
    }

    /// The minimum and maximum corners of the vertices.
    pub fn bounds(&self) -> (DVec3, DVec3) {
        bounds(&self.positions)
    }

    /// The mesh in `f32`, every coordinate rounded to the OBJ grid.
    pub fn to_mesh(&self) -> TriMesh {
        TriMesh::new(self.positions.iter().map(|p| quantize_point(*p)).collect(), self.triangles.clone())
    }
}

/// The minimum and maximum corners of a point set (zero for an empty set).
pub(crate) fn bounds(points: &[DVec3]) -> (DVec3, DVec3) {
    let mut it = points.iter();
    let Some(&first) = it.next() else { return (DVec3::ZERO, DVec3::ZERO) };
    it.fold((first, first), |(lo, hi), p| (lo.min(*p), hi.max(*p)))
}

/// Rounds a coordinate to the OBJ grid (6 decimals) and gives the `f32` that parsing the
/// written digits gives back, so that a generated mesh equals the mesh read from its file.
pub(crate) fn quantize(x: f64) -> f32 {
    let q: f32 = format!("{x:.6}").parse().expect("a formatted float parses");
    if q == 0.0 { 0.0 } else { q }
}

/// [`quantize`] for each coordinate.
pub(crate) fn quantize_point(p: DVec3) -> Vec3 {
    Vec3::new(quantize(p.x), quantize(p.y), quantize(p.z))
}

/// Convex pie slices of a solid that is convex and built from stacked rings around +z (ring
/// `i`'s point `k` at the same angle in every ring), each slice the points of its angles in
/// every ring plus the points on the axis (the poles).
///
/// Why slices rather than one hull: parry 0.31 gives a contact manifold at most the first four
/// vertices of a face (`ConvexPolyhedron::local_support_feature`), so a flat n-gon base lets
/// a body rest on a sliver of its base and rock. A slice of two steps has a base of four
/// vertices (the centre and three rim points), and the slices together hold the whole base.
pub(crate) fn pie_slices(rings: &[Vec<DVec3>], axis: &[DVec3], slices: usize) -> Vec<(String, Vec<DVec3>)> {
    let n = rings[0].len();
    assert!(n.is_multiple_of(slices), "{n} ring points do not split into {slices} slices");
    let per = n / slices;
    (0..slices)
        .map(|j| {
            let mut points: Vec<DVec3> = axis.to_vec();
            for ring in rings {
                points.extend((j * per..=(j + 1) * per).map(|k| ring[k % n]));
            }
            (format!("slice_{j:02}"), points)
        })
        .collect()
}

/// The rings and the axis points (poles) of a surface of revolution, as
/// [`MeshBuilder::revolve`] places them.
pub(crate) fn revolved_rings(profile: &[[f64; 2]], segments: usize) -> (Vec<Vec<DVec3>>, Vec<DVec3>) {
    let mut rings = Vec::new();
    let mut axis = Vec::new();
    for &[r, z] in profile {
        if r <= 0.0 {
            axis.push(DVec3::new(0.0, 0.0, z));
        } else {
            rings.push(
                (0..segments)
                    .map(|k| {
                        let (s, c) = unit_angle(k, segments);
                        DVec3::new(r * c, r * s, z)
                    })
                    .collect(),
            );
        }
    }
    (rings, axis)
}

/// The convex hull of `points`, computed on their grid-rounded values so that the written hull
/// is exactly convex in the numbers a reader gets.
///
/// Panics on a degenerate (flat) point set: the generators never make one.
pub(crate) fn convex_hull(points: &[DVec3]) -> TriMesh {
    let q: Vec<Vec3> = points.iter().map(|p| quantize_point(*p)).collect();
    let (positions, triangles) =
        parry3d::transformation::try_convex_hull(&q).expect("a collision piece spans a volume");
    TriMesh::new(positions, triangles)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn revolved_cylinder_is_outward_and_closed() {
        let m = MeshBuilder::revolve(&[[0.0, 0.0], [1.0, 0.0], [1.0, 2.0], [0.0, 2.0]], 64);
        let exact = std::f64::consts::PI * 2.0;
        assert!((m.signed_volume() - exact).abs() / exact < 0.01, "{}", m.signed_volume());
    }

    #[test]
    fn hollow_profile_has_the_shell_volume() {
        // A cup: outer radius 2, inner 1, height 2, bottom 1 thick.
        let m = MeshBuilder::revolve(&[[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [1.0, 2.0], [1.0, 1.0], [0.0, 1.0]], 256);
        let exact = std::f64::consts::PI * (4.0 * 2.0 - 1.0 * 1.0);
        assert!((m.signed_volume() - exact).abs() / exact < 0.01, "{}", m.signed_volume());
    }

    #[test]
    fn sweep_is_outward_for_either_handedness() {
        for v in [DVec3::Z, -DVec3::Z] {
            let sections: Vec<Section> = (0..5)
                .map(|i| Section {
                    centre: DVec3::new(i as f64, 0.0, 0.0),
                    u: DVec3::Y,
                    v,
                    radius_u: 1.0,
                    radius_v: 0.5,
                    staggered: false,
                })
                .collect();
            let m = MeshBuilder::sweep(&sections, 64);
            let exact = std::f64::consts::PI * 0.5 * 4.0;
            assert!((m.signed_volume() - exact).abs() / exact < 0.01, "{}", m.signed_volume());
        }
    }

    #[test]
    fn centroid_of_a_shifted_cylinder() {
        let mut m = MeshBuilder::revolve(&[[0.0, 0.0], [1.0, 0.0], [1.0, 2.0], [0.0, 2.0]], 32);
        m.map(|p| p + DVec3::new(3.0, 0.0, 0.0));
        assert!((m.centroid() - DVec3::new(3.0, 0.0, 1.0)).length() < 1e-9, "{}", m.centroid());
    }

    #[test]
    fn quantize_matches_what_a_reader_parses() {
        for x in [0.0375, -0.0000001, 0.1234565, 1.0 / 3.0] {
            let q = quantize(x);
            let written = format!("{q:.6}");
            assert_eq!(written.parse::<f32>().unwrap(), q);
            assert!((q as f64 - x).abs() <= 5.1e-7);
        }
        assert_eq!(quantize(-0.0000001).to_bits(), 0.0f32.to_bits());
    }

    #[test]
    fn quarter_turns_are_exact() {
        assert_eq!(unit_angle(12, 48), (1.0, 0.0));
        assert_eq!(unit_angle(36, 48), (-1.0, 0.0));
    }
}
