//! Indexed triangle meshes: the shared geometry of object assets, robot links and the renderer.
//!
//! Meshes are plain data in `f32` metres with counter-clockwise (outward) winding. Objects use
//! the catalogue convention: +z up, the origin at the centre of the footprint on the resting
//! plane (the lowest point at z = 0).

use crate::math::{Pose3, Vec3};

/// An indexed triangle mesh.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriMesh {
    /// Vertex positions in metres.
    pub positions: Vec<Vec3>,
    /// Triangles as indices into `positions`, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
}

/// An axis-aligned bounding box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    /// The minimum corner.
    pub min: Vec3,
    /// The maximum corner.
    pub max: Vec3,
}

impl Aabb {
    /// The box's edge lengths.
    pub fn extents(&self) -> Vec3 {
        self.max - self.min
    }

    /// The box's centre.
    pub fn center(&self) -> Vec3 {
        0.5 * (self.min + self.max)
    }
}

impl TriMesh {
    /// A mesh from positions and triangles.
    pub fn new(positions: Vec<Vec3>, triangles: Vec<[u32; 3]>) -> Self {
        Self { positions, triangles }
    }

    /// The bounding box of the vertices (a zero box at the origin for an empty mesh).
    pub fn aabb(&self) -> Aabb {
        let mut it = self.positions.iter();
        let Some(first) = it.next() else {
            return Aabb { min: Vec3::ZERO, max: Vec3::ZERO };
        };
        let (mut min, mut max) = (*first, *first);
        for p in it {
            min = min.min(*p);
            max = max.max(*p);
        }
        Aabb { min, max }
    }

    /// Signed enclosed volume in cubic metres (positive for a closed, outward-wound mesh).
    pub fn volume_m3(&self) -> f32 {
        // Sum of signed tetrahedra against the origin, accumulated in f64 for large meshes.
        let mut v = 0.0f64;
        for t in &self.triangles {
            let [a, b, c] = self.corners(t);
            v += a.as_dvec3().dot(b.as_dvec3().cross(c.as_dvec3()));
        }
        (v / 6.0) as f32
    }

    /// Total surface area in square metres.
    pub fn area_m2(&self) -> f32 {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = self.corners(t);
                0.5 * (b - a).cross(c - a).length()
            })
            .sum()
    }

    /// The three corner positions of a triangle.
    pub fn corners(&self, t: &[u32; 3]) -> [Vec3; 3] {
        [self.positions[t[0] as usize], self.positions[t[1] as usize], self.positions[t[2] as usize]]
    }

    /// Unit normal of each triangle (zero for a degenerate triangle).
    pub fn face_normals(&self) -> Vec<Vec3> {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = self.corners(t);
                (b - a).cross(c - a).normalize_or_zero()
            })
            .collect()
    }

    /// Area-weighted vertex normals, for smooth shading.
    pub fn vertex_normals(&self) -> Vec<Vec3> {
        let mut n = vec![Vec3::ZERO; self.positions.len()];
        for t in &self.triangles {
            let [a, b, c] = self.corners(t);
            let face = (b - a).cross(c - a);
            for &i in t {
                n[i as usize] += face;
            }
        }
        n.into_iter().map(|v| v.normalize_or_zero()).collect()
    }

    /// Appends another mesh (its indices shifted).
    pub fn append(&mut self, other: &TriMesh) {
        let base = self.positions.len() as u32;
        self.positions.extend_from_slice(&other.positions);
        self.triangles.extend(other.triangles.iter().map(|t| [t[0] + base, t[1] + base, t[2] + base]));
    }

    /// The mesh with every vertex mapped through `pose`.
    pub fn transformed(&self, pose: &Pose3) -> TriMesh {
        TriMesh {
            positions: self.positions.iter().map(|p| pose.transform_point(*p)).collect(),
            triangles: self.triangles.clone(),
        }
    }

    /// The mesh scaled per axis.
    pub fn scaled(&self, scale: Vec3) -> TriMesh {
        TriMesh { positions: self.positions.iter().map(|p| *p * scale).collect(), triangles: self.triangles.clone() }
    }

    /// An axis-aligned box of edge lengths `size_m` centred at the origin.
    pub fn cuboid(size_m: Vec3) -> TriMesh {
        let h = 0.5 * size_m;
        let mut positions = Vec::with_capacity(8);
        for i in 0..8u32 {
            let s = Vec3::new(
                if i & 1 == 0 { -1.0 } else { 1.0 },
                if i & 2 == 0 { -1.0 } else { 1.0 },
                if i & 4 == 0 { -1.0 } else { 1.0 },
            );
            positions.push(s * h);
        }
        // Two triangles per face, outward winding.
        let triangles = vec![
            [0, 2, 3],
            [0, 3, 1], // -z
            [4, 5, 7],
            [4, 7, 6], // +z
            [0, 1, 5],
            [0, 5, 4], // -y
            [2, 6, 7],
            [2, 7, 3], // +y
            [0, 4, 6],
            [0, 6, 2], // -x
            [1, 3, 7],
            [1, 7, 5], // +x
        ];
        TriMesh { positions, triangles }
    }

    /// A closed cylinder about +z, centred at the origin, with `segments` around.
    pub fn cylinder(radius_m: f32, length_m: f32, segments: u32) -> TriMesh {
        let profile =
            [(0.0, -0.5 * length_m), (radius_m, -0.5 * length_m), (radius_m, 0.5 * length_m), (0.0, 0.5 * length_m)];
        TriMesh::lathe(&profile, segments)
    }

    /// A UV sphere of `radius_m` centred at the origin.
    pub fn sphere(radius_m: f32, segments: u32, rings: u32) -> TriMesh {
        let profile: Vec<(f32, f32)> = (0..=rings)
            .map(|i| {
                let theta = std::f32::consts::PI * i as f32 / rings as f32;
                (radius_m * theta.sin(), -radius_m * theta.cos())
            })
            .collect();
        TriMesh::lathe(&profile, segments)
    }

    /// A surface of revolution about +z.
    ///
    /// `profile` lists (radius, z) from bottom to top; a point with radius 0 is a pole, closed
    /// with a fan. The profile must start and end on the axis for a closed mesh.
    pub fn lathe(profile: &[(f32, f32)], segments: u32) -> TriMesh {
        let seg = segments.max(3);
        let mut positions = Vec::new();
        // Index of the first vertex of each profile point (a pole has one vertex).
        let mut starts = Vec::with_capacity(profile.len());
        for &(r, z) in profile {
            starts.push(positions.len() as u32);
            if r <= 0.0 {
                positions.push(Vec3::new(0.0, 0.0, z));
            } else {
                for k in 0..seg {
                    let phi = std::f32::consts::TAU * k as f32 / seg as f32;
                    positions.push(Vec3::new(r * phi.cos(), r * phi.sin(), z));
                }
            }
        }
        let mut triangles = Vec::new();
        for i in 0..profile.len().saturating_sub(1) {
            let (a_pole, b_pole) = (profile[i].0 <= 0.0, profile[i + 1].0 <= 0.0);
            let (a, b) = (starts[i], starts[i + 1]);
            for k in 0..seg {
                let k1 = (k + 1) % seg;
                match (a_pole, b_pole) {
                    (true, true) => {}
                    (true, false) => triangles.push([a, b + k1, b + k]),
                    (false, true) => triangles.push([a + k, a + k1, b]),
                    (false, false) => {
                        triangles.push([a + k, a + k1, b + k1]);
                        triangles.push([a + k, b + k1, b + k]);
                    }
                }
            }
        }
        // Bottom-to-top profile and counter-clockwise phi: these windings face outward.
        TriMesh { positions, triangles }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cuboid_volume_area_and_outward_normals() {
        let m = TriMesh::cuboid(Vec3::new(1.0, 2.0, 3.0));
        assert!((m.volume_m3() - 6.0).abs() < 1e-5);
        assert!((m.area_m2() - 22.0).abs() < 1e-5);
        for (t, n) in m.triangles.iter().zip(m.face_normals()) {
            let c = m.corners(t).iter().copied().sum::<Vec3>() / 3.0;
            assert!(n.dot(c) > 0.0, "inward face {t:?}");
        }
    }

    #[test]
    fn lathe_sphere_and_cylinder_approach_analytic_volumes() {
        let s = TriMesh::sphere(0.05, 64, 32);
        let exact = 4.0 / 3.0 * std::f32::consts::PI * 0.05f32.powi(3);
        assert!((s.volume_m3() - exact).abs() / exact < 0.01);
        let c = TriMesh::cylinder(0.03, 0.1, 64);
        let exact = std::f32::consts::PI * 0.03f32.powi(2) * 0.1;
        assert!((c.volume_m3() - exact).abs() / exact < 0.01);
        let bb = c.aabb().extents();
        assert!((bb.z - 0.1).abs() < 1e-6 && (bb.x - 0.06).abs() < 1e-6);
    }

    #[test]
    fn append_and_transform_keep_volume() {
        let mut m = TriMesh::cuboid(Vec3::ONE);
        let moved = TriMesh::cuboid(Vec3::ONE).transformed(&Pose3::from_translation(Vec3::new(3.0, 0.0, 0.0)));
        m.append(&moved);
        assert!((m.volume_m3() - 2.0).abs() < 1e-4);
        assert_eq!(m.positions.len(), 16);
    }
}
