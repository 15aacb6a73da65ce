//! Antipodal contact pairs on a surface: the candidate generation of Dex-Net / GPD.
//!
//! A point is sampled on the surface (area-weighted), a closing direction is drawn inside the
//! friction cone about its inward normal, and the ray along it finds the opposite surface.
//! The pair is antipodal when that direction also lies in the opposite point's friction cone,
//! so that two parallel pads squeezing there resist any small disturbance (force closure with
//! soft-finger contacts, for a friction coefficient `friction`).

use parry3d::query::{Ray, RayCast};
use parry3d::shape::TriMesh as ParryTriMesh;
use rand::RngExt;

use crate::geometry::TriMesh;
use crate::math::{Pose3, Vec3};
use crate::rng::TrialRng;

/// Two contact points of a parallel-jaw pinch.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactPair {
    /// The first contact, world metres.
    pub p1: Vec3,
    /// Outward surface normal at `p1`.
    pub n1: Vec3,
    /// The second contact.
    pub p2: Vec3,
    /// Outward surface normal at `p2`.
    pub n2: Vec3,
}

impl ContactPair {
    /// Distance between the contacts, metres.
    pub fn width_m(&self) -> f32 {
        (self.p2 - self.p1).length()
    }

    /// Unit direction from `p1` to `p2`.
    pub fn axis(&self) -> Vec3 {
        (self.p2 - self.p1).normalize_or_zero()
    }

    /// The larger of the two angles between the pinch axis and the inward normals, radians;
    /// the pinch is force closure for any friction coefficient above its tangent.
    pub fn cone_angle_rad(&self) -> f32 {
        let d = self.axis();
        let a1 = d.dot(-self.n1).clamp(-1.0, 1.0).acos();
        let a2 = (-d).dot(-self.n2).clamp(-1.0, 1.0).acos();
        a1.max(a2)
    }
}

/// A mesh prepared for sampling and ray casts, in world coordinates.
pub struct SurfaceSampler {
    mesh: TriMesh,
    normals: Vec<Vec3>,
    cumulative_area: Vec<f32>,
    shape: ParryTriMesh,
}

impl SurfaceSampler {
    /// Prepares `mesh` placed at `world_from_mesh`. Returns `None` for a mesh parry rejects.
    pub fn new(mesh: &TriMesh, world_from_mesh: &Pose3) -> Option<Self> {
        let mesh = mesh.transformed(world_from_mesh);
        let normals = mesh.face_normals();
        let mut total = 0.0;
        let cumulative_area = mesh
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = mesh.corners(t);
                total += 0.5 * (b - a).cross(c - a).length();
                total
            })
            .collect();
        let shape = ParryTriMesh::new(mesh.positions.clone(), mesh.triangles.clone()).ok()?;
        Some(Self { mesh, normals, cumulative_area, shape })
    }

    /// A uniformly random surface point and its outward normal.
    pub fn sample_point(&self, rng: &mut TrialRng) -> (Vec3, Vec3) {
        let total = *self.cumulative_area.last().unwrap_or(&0.0);
        let r = rng.random_range(0.0..total.max(f32::MIN_POSITIVE));
        let i = self.cumulative_area.partition_point(|&c| c < r).min(self.mesh.triangles.len() - 1);
        let [a, b, c] = self.mesh.corners(&self.mesh.triangles[i]);
        let (mut u, mut v): (f32, f32) = (rng.random(), rng.random());
        if u + v > 1.0 {
            u = 1.0 - u;
            v = 1.0 - v;
        }
        (a + (b - a) * u + (c - a) * v, self.normals[i])
    }

    /// Casts a ray from inside the surface at `p` along `dir` and returns where it leaves the
    /// solid and the outward normal there.
    pub fn exit_point(&self, p: Vec3, dir: Vec3, max_m: f32) -> Option<(Vec3, Vec3)> {
        let origin = p + dir * 1e-4;
        let ray = Ray::new(origin, dir);
        let hit = self.shape.cast_local_ray_and_get_normal(&ray, max_m, false)?;
        let normal = if hit.normal.dot(dir) < 0.0 { -hit.normal } else { hit.normal };
        Some((ray.point_at(hit.time_of_impact), normal))
    }

    /// The mesh in world coordinates.
    pub fn mesh(&self) -> &TriMesh {
        &self.mesh
    }
}

/// Parameters of antipodal sampling.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AntipodalParams {
    /// Friction coefficient defining the cones (default for oracle grasps: 0.4).
    pub friction: f32,
    /// Narrowest pinch, metres.
    pub min_width_m: f32,
    /// Widest pinch, metres (the stroke less a clearance).
    pub max_width_m: f32,
    /// Surface points to try.
    pub samples: usize,
}

/// Samples antipodal contact pairs: for each surface point, one closing direction drawn
/// uniformly inside its friction cone.
pub fn antipodal_pairs(surface: &SurfaceSampler, params: &AntipodalParams, rng: &mut TrialRng) -> Vec<ContactPair> {
    let half_angle = params.friction.atan();
    let mut pairs = Vec::new();
    for _ in 0..params.samples {
        let (p1, n1) = surface.sample_point(rng);
        let dir = sample_in_cone(-n1, half_angle, rng);
        let Some((p2, n2)) = surface.exit_point(p1, dir, params.max_width_m + 0.01) else { continue };
        let pair = ContactPair { p1, n1, p2, n2 };
        let w = pair.width_m();
        if w < params.min_width_m || w > params.max_width_m {
            continue;
        }
        if pair.cone_angle_rad() <= half_angle {
            pairs.push(pair);
        }
    }
    pairs
}

/// A unit vector uniformly distributed on the spherical cap of `half_angle` about `axis`.
pub fn sample_in_cone(axis: Vec3, half_angle: f32, rng: &mut TrialRng) -> Vec3 {
    let cos_max = half_angle.cos();
    let cos_t = 1.0 - rng.random::<f32>() * (1.0 - cos_max);
    let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
    let phi = rng.random_range(0.0..std::f32::consts::TAU);
    let (u, v) = axis.any_orthonormal_pair();
    (axis * cos_t + (u * phi.cos() + v * phi.sin()) * sin_t).normalize()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::{Stream, trial_rng};

    #[test]
    fn box_pinches_are_across_parallel_faces() {
        let mesh = TriMesh::cuboid(Vec3::new(0.06, 0.04, 0.1));
        let s = SurfaceSampler::new(&mesh, &Pose3::IDENTITY).unwrap();
        let params = AntipodalParams { friction: 0.4, min_width_m: 0.005, max_width_m: 0.09, samples: 500 };
        let mut rng = trial_rng(1, 0, Stream::Perception);
        let pairs = antipodal_pairs(&s, &params, &mut rng);
        assert!(pairs.len() > 100, "{}", pairs.len());
        for p in &pairs {
            // Parallel faces: the normals are opposite.
            assert!(p.n1.dot(p.n2) < -0.99, "{p:?}");
            assert!(p.width_m() <= 0.09);
        }
        // The 0.1 m dimension is too wide for the stroke: no pair along z.
        assert!(pairs.iter().all(|p| p.axis().z.abs() < 0.5));
    }

    #[test]
    fn cone_samples_stay_in_the_cone() {
        let mut rng = trial_rng(2, 0, Stream::Perception);
        for _ in 0..1000 {
            let d = sample_in_cone(Vec3::Z, 0.3, &mut rng);
            assert!((d.length() - 1.0).abs() < 1e-5);
            assert!(d.z >= 0.3f32.cos() - 1e-5);
        }
    }
}
