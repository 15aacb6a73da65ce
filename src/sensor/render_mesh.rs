//! A mesh prepared once for rendering: crease-aware corner normals and per-triangle barycentric data.

use std::collections::HashMap;

use crate::geometry::{Aabb, TriMesh};
use crate::math::Vec3;

/// How a mesh is prepared for rendering.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshOptions {
    /// Edges whose faces meet at more than this angle stay sharp; smaller angles are smoothed
    /// (default: 40 degrees: spheres and cylinder sides look round, box edges and can rims stay crisp).
    pub crease_angle_deg: f32,
    /// Render both sides of each triangle (default: false; closed outward-wound meshes are
    /// back-face culled, which halves the work). Open meshes (with edges that only one
    /// triangle uses, such as a single plane or a cup without a bottom) are always drawn
    /// double-sided, so that they show no holes.
    pub double_sided: bool,
}

impl Default for MeshOptions {
    fn default() -> Self {
        Self { crease_angle_deg: 40.0, double_sided: false }
    }
}

/// Per-triangle data for turning a point on the triangle into barycentric coordinates:
/// `b = ub . (p - a)` and `c = uc . (p - a)` are the weights of corners 1 and 2.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct TriBary {
    pub(crate) a: Vec3,
    pub(crate) ub: Vec3,
    pub(crate) uc: Vec3,
}

/// A triangle mesh in its own frame, prepared once and shared (`Arc`) by every frame that draws it.
///
/// ```
/// use graspbench::geometry::TriMesh;
/// use graspbench::sensor::RenderMesh;
/// let mesh = RenderMesh::new(&TriMesh::sphere(0.037, 48, 24));
/// assert_eq!(mesh.triangle_count(), 48 * 24 * 2 - 2 * 48);
/// ```
#[derive(Clone, Debug)]
pub struct RenderMesh {
    pub(crate) positions: Vec<Vec3>,
    pub(crate) triangles: Vec<[u32; 3]>,
    /// Unit normal at each corner of each triangle (crease-aware smoothing).
    pub(crate) corner_normals: Vec<[Vec3; 3]>,
    /// Unit geometric normal of each triangle.
    pub(crate) face_normals: Vec<Vec3>,
    /// Whether a triangle's corner normals all equal its face normal (no interpolation needed).
    pub(crate) flat: Vec<bool>,
    pub(crate) bary: Vec<TriBary>,
    pub(crate) double_sided: bool,
    aabb: Aabb,
    bound_center: Vec3,
    bound_radius: f32,
}

impl RenderMesh {
    /// Prepares a mesh with the default [`MeshOptions`].
    pub fn new(mesh: &TriMesh) -> Self {
        Self::with_options(mesh, &MeshOptions::default())
    }

    /// Prepares a mesh. Degenerate (zero-area) triangles are dropped; vertices at the same
    /// position are welded for smoothing, so meshes stored as triangle soups still shade smoothly.
    pub fn with_options(mesh: &TriMesh, options: &MeshOptions) -> Self {
        let positions = mesh.positions.clone();
        let triangles: Vec<[u32; 3]> = mesh
            .triangles
            .iter()
            .copied()
            .filter(|t| {
                let [a, b, c] = mesh.corners(t);
                (b - a).cross(c - a).length_squared() > 1e-24
            })
            .collect();
        let raw_normals: Vec<Vec3> = triangles
            .iter()
            .map(|t| {
                let [a, b, c] = mesh.corners(t);
                (b - a).cross(c - a)
            })
            .collect();
        let face_normals: Vec<Vec3> = raw_normals.iter().map(|n| n.normalize_or_zero()).collect();

        // Weld vertices by exact position, then list the triangles around each welded vertex.
        let mut weld: HashMap<[u32; 3], u32> = HashMap::new();
        let canon: Vec<u32> = positions
            .iter()
            .map(|p| {
                let key = [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()];
                let next = weld.len() as u32;
                *weld.entry(key).or_insert(next)
            })
            .collect();
        let n_canon = weld.len();
        let mut start = vec![0u32; n_canon + 1];
        for t in &triangles {
            for &i in t {
                start[canon[i as usize] as usize + 1] += 1;
            }
        }
        for i in 0..n_canon {
            start[i + 1] += start[i];
        }
        let mut fill = start.clone();
        let mut incident = vec![0u32; start[n_canon] as usize];
        for (ti, t) in triangles.iter().enumerate() {
            for &i in t {
                let c = canon[i as usize] as usize;
                incident[fill[c] as usize] = ti as u32;
                fill[c] += 1;
            }
        }

        // An edge used by one triangle only: the mesh is open and its inside can be seen.
        let mut edge_uses: HashMap<(u32, u32), u32> = HashMap::new();
        for t in &triangles {
            for k in 0..3 {
                let (a, b) = (canon[t[k] as usize], canon[t[(k + 1) % 3] as usize]);
                *edge_uses.entry((a.min(b), a.max(b))).or_insert(0) += 1;
            }
        }
        let open = edge_uses.values().any(|&n| n == 1);

        let cos_crease = options.crease_angle_deg.to_radians().cos();
        let corner_normals: Vec<[Vec3; 3]> = triangles
            .iter()
            .enumerate()
            .map(|(ti, t)| {
                let own = face_normals[ti];
                t.map(|i| {
                    let c = canon[i as usize] as usize;
                    let mut sum = Vec3::ZERO;
                    for &other in &incident[start[c] as usize..start[c + 1] as usize] {
                        if face_normals[other as usize].dot(own) >= cos_crease {
                            sum += raw_normals[other as usize];
                        }
                    }
                    sum.try_normalize().unwrap_or(own)
                })
            })
            .collect();

        let flat = corner_normals
            .iter()
            .zip(&face_normals)
            .map(|(c, f)| c.iter().all(|n| (*n - *f).length_squared() < 1e-12))
            .collect();
        let bary = triangles
            .iter()
            .zip(&raw_normals)
            .map(|(t, &n)| {
                let [a, b, c] = mesh.corners(t);
                let nn = n.length_squared();
                TriBary { a, ub: (c - a).cross(n) / nn, uc: n.cross(b - a) / nn }
            })
            .collect();

        let aabb = mesh.aabb();
        let bound_center = aabb.center();
        let bound_radius = positions.iter().map(|p| (*p - bound_center).length()).fold(0.0, f32::max);
        Self {
            positions,
            triangles,
            corner_normals,
            face_normals,
            flat,
            bary,
            double_sided: options.double_sided || open,
            aabb,
            bound_center,
            bound_radius,
        }
    }

    /// The number of triangles drawn.
    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// The number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    /// The bounding box in the mesh frame.
    pub fn aabb(&self) -> Aabb {
        self.aabb
    }

    /// A bounding sphere in the mesh frame: centre and radius.
    pub fn bounding_sphere(&self) -> (Vec3, f32) {
        (self.bound_center, self.bound_radius)
    }

    /// Whether both sides of the triangles are drawn.
    pub fn is_double_sided(&self) -> bool {
        self.double_sided
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_corners_keep_face_normals_and_sphere_is_smooth() {
        let cube = RenderMesh::new(&TriMesh::cuboid(Vec3::ONE));
        for (n3, f) in cube.corner_normals.iter().zip(&cube.face_normals) {
            for n in n3 {
                assert!((*n - *f).length() < 1e-6);
            }
        }
        let s = RenderMesh::new(&TriMesh::sphere(1.0, 32, 16));
        for (t, n3) in s.triangles.iter().zip(&s.corner_normals) {
            for (k, n) in n3.iter().enumerate() {
                let p = s.positions[t[k] as usize];
                assert!((*n - p.normalize()).length() < 0.05, "{n} vs {p}");
            }
        }
    }

    #[test]
    fn open_meshes_are_drawn_double_sided() {
        let closed = RenderMesh::new(&TriMesh::cylinder(0.03, 0.1, 12));
        assert!(!closed.is_double_sided());
        let mut cup = TriMesh::cylinder(0.03, 0.1, 12);
        // Drop the top cap: the triangles that touch the top pole.
        let top = cup.positions.len() as u32 - 1;
        cup.triangles.retain(|t| !t.contains(&top));
        assert!(RenderMesh::new(&cup).is_double_sided());
    }

    #[test]
    fn barycentric_data_reproduces_corners() {
        let m = RenderMesh::new(&TriMesh::cylinder(0.03, 0.1, 12));
        for (t, b) in m.triangles.iter().zip(&m.bary) {
            for (k, want) in [(0usize, (0.0, 0.0)), (1, (1.0, 0.0)), (2, (0.0, 1.0))] {
                let p = m.positions[t[k] as usize] - b.a;
                assert!((b.ub.dot(p) - want.0).abs() < 1e-4 && (b.uc.dot(p) - want.1).abs() < 1e-4);
            }
        }
    }
}
