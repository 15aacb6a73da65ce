//! The table as the camera sees it: the dominant near-horizontal plane of a cloud, found by
//! RANSAC and refined by least squares.
//!
//! The analytic detector must keep its fingers off the table, including where objects hide it
//! from the camera; a plane fitted to the observed depth covers both (rule 4: nothing here
//! reads the scene's ground truth, only the world's up direction the robot is mounted by).

use rand::RngExt;

use crate::math::Vec3;
use crate::rng::TrialRng;

/// A plane `normal · p = offset` with a unit normal pointing up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TablePlane {
    /// Unit normal, upward.
    pub normal: Vec3,
    /// `normal · p` on the plane.
    pub offset: f32,
}

impl TablePlane {
    /// Signed height of `p` above the plane, metres.
    pub fn height(&self, p: Vec3) -> f32 {
        self.normal.dot(p) - self.offset
    }
}

/// Settings of the plane fit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlaneFit {
    /// Points within this distance count as inliers, metres (default: 0.004, a few times the
    /// sensor's noise at 0.6 m).
    pub inlier_m: f32,
    /// Hypotheses tried (default: 60).
    pub iterations: usize,
    /// Points the hypotheses are scored on (default: 3000).
    pub subsample: usize,
    /// Largest angle between the plane's normal and the world's up, degrees (default: 20).
    pub max_tilt_deg: f32,
}

impl Default for PlaneFit {
    fn default() -> Self {
        Self { inlier_m: 0.004, iterations: 60, subsample: 3000, max_tilt_deg: 20.0 }
    }
}

/// The dominant near-horizontal plane of `points` (z up), or `None` when no hypothesis finds
/// a tenth of the points.
pub fn fit_table_plane(points: &[Vec3], fit: &PlaneFit, rng: &mut TrialRng) -> Option<TablePlane> {
    if points.len() < 3 {
        return None;
    }
    let stride = (points.len() / fit.subsample.max(1)).max(1);
    let sample: Vec<Vec3> = points.iter().step_by(stride).copied().collect();
    let cos_tilt = fit.max_tilt_deg.to_radians().cos();
    let mut best: Option<(usize, TablePlane)> = None;
    for _ in 0..fit.iterations {
        let [a, b, c] = [0; 3].map(|_| sample[rng.random_range(0..sample.len())]);
        let mut n = (b - a).cross(c - a);
        if n.length_squared() < 1e-12 {
            continue;
        }
        n = n.normalize();
        if n.z < 0.0 {
            n = -n;
        }
        if n.z < cos_tilt {
            continue;
        }
        let plane = TablePlane { normal: n, offset: n.dot(a) };
        let inliers = sample.iter().filter(|p| plane.height(**p).abs() <= fit.inlier_m).count();
        // Ties and near-ties go to the lower plane: object tops are planes too, the table is
        // under them.
        let better = match &best {
            None => true,
            Some((k, p)) => inliers > *k || (inliers == *k && plane.offset < p.offset),
        };
        if better {
            best = Some((inliers, plane));
        }
    }
    let (count, plane) = best?;
    if count * 10 < sample.len() {
        return None;
    }
    Some(refine(&sample, plane, fit.inlier_m))
}

/// Least-squares plane through the inliers of `plane` (z as a function of x and y).
fn refine(points: &[Vec3], plane: TablePlane, inlier_m: f32) -> TablePlane {
    let inliers: Vec<Vec3> = points.iter().copied().filter(|p| plane.height(*p).abs() <= inlier_m).collect();
    if inliers.len() < 3 {
        return plane;
    }
    let n = inliers.len() as f64;
    let mean = inliers.iter().fold(glamx::DVec3::ZERO, |s, p| s + p.as_dvec3()) / n;
    let (mut xx, mut xy, mut yy, mut xz, mut yz) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for p in &inliers {
        let d = p.as_dvec3() - mean;
        xx += d.x * d.x;
        xy += d.x * d.y;
        yy += d.y * d.y;
        xz += d.x * d.z;
        yz += d.y * d.z;
    }
    let det = xx * yy - xy * xy;
    if det.abs() < 1e-18 {
        return plane;
    }
    // z - mean.z = gx (x - mean.x) + gy (y - mean.y)
    let gx = (xz * yy - yz * xy) / det;
    let gy = (yz * xx - xz * xy) / det;
    let normal = glamx::DVec3::new(-gx, -gy, 1.0).normalize();
    TablePlane { normal: normal.as_vec3(), offset: normal.dot(mean) as f32 }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::{Stream, trial_rng};

    #[test]
    fn finds_the_table_under_a_box_top() {
        let mut points = Vec::new();
        for i in 0..60 {
            for j in 0..60 {
                let (x, y) = (i as f32 * 0.01 - 0.3, j as f32 * 0.01 - 0.3);
                // A slightly wavy table at z = 0.002 and a box top at z = 0.05 over a quarter.
                let top = x > 0.0 && y > 0.0;
                let z = if top { 0.05 } else { 0.002 + 0.0005 * ((i * 7 + j * 3) % 5) as f32 * 0.2 };
                points.push(Vec3::new(x, y, z));
            }
        }
        let mut rng = trial_rng(1, 0, Stream::Perception);
        let plane = fit_table_plane(&points, &PlaneFit::default(), &mut rng).unwrap();
        assert!(plane.normal.z > 0.999, "{plane:?}");
        assert!(plane.height(Vec3::new(0.0, 0.0, 0.002)).abs() < 0.001, "{plane:?}");
    }
}
