//! Surface normals of a point cloud: PCA over the neighbours within a radius, found through a
//! uniform grid, oriented toward the camera.

use glamx::{DMat3, DSymmetricEigen3, DVec3};
use rayon::prelude::*;

use crate::math::Vec3;

use super::PointCloud;
use super::voxel::{CellMap, cell_key, cell_of, pack_cell};

/// How normals are estimated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NormalOptions {
    /// Neighbours within this distance count (default: 0.01 m, about ten pixels at 0.6 m).
    pub radius_m: f32,
    /// At most this many of the nearest neighbours are used (default: 30).
    pub max_neighbours: usize,
    /// With fewer neighbours (the point included) the normal is left zero (default: 5).
    pub min_neighbours: usize,
}

impl Default for NormalOptions {
    fn default() -> Self {
        Self { radius_m: 0.01, max_neighbours: 30, min_neighbours: 5 }
    }
}

/// Estimates a unit normal for every point (into `cloud.normals`): the direction of least
/// variance of its neighbours, flipped to face `viewpoint` (the camera centre, in the cloud's
/// frame). Runs in parallel; the result does not depend on the number of threads.
pub fn estimate_normals(cloud: &mut PointCloud, options: &NormalOptions, viewpoint: Vec3) {
    let r = options.radius_m.max(1e-6);
    let inv = 1.0 / r;
    // Points sorted by grid cell; each cell's run found through a map.
    let mut order: Vec<(u64, u32)> =
        cloud.points.iter().enumerate().map(|(i, p)| (cell_key(*p, inv), i as u32)).collect();
    order.sort_unstable();
    let mut cells: CellMap<(u32, u32)> = CellMap::with_capacity_and_hasher(order.len() / 4 + 1, Default::default());
    let mut start = 0;
    while start < order.len() {
        let mut end = start;
        while end < order.len() && order[end].0 == order[start].0 {
            end += 1;
        }
        cells.insert(order[start].0, (start as u32, end as u32));
        start = end;
    }
    let points = &cloud.points;
    // The points in cell order, so that a cell's points are contiguous in memory.
    let sorted: Vec<Vec3> = order.iter().map(|&(_, i)| points[i as usize]).collect();
    let r2 = r * r;
    let normals: Vec<Vec3> = points
        .par_iter()
        .map_init(Vec::new, |near: &mut Vec<(f32, u32)>, &p| {
            near.clear();
            let [cx, cy, cz] = cell_of(p, inv);
            for dz in -1..=1 {
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        if let Some(&(s, e)) = cells.get(&pack_cell([cx + dx, cy + dy, cz + dz])) {
                            for (k, q) in sorted[s as usize..e as usize].iter().enumerate() {
                                let d2 = (*q - p).length_squared();
                                if d2 <= r2 {
                                    near.push((d2, s + k as u32));
                                }
                            }
                        }
                    }
                }
            }
            if near.len() > options.max_neighbours && options.max_neighbours > 0 {
                near.select_nth_unstable_by(options.max_neighbours - 1, |a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                near.truncate(options.max_neighbours);
            }
            if near.len() < options.min_neighbours.max(3) {
                return Vec3::ZERO;
            }
            let n = pca_normal(near.iter().map(|&(_, j)| sorted[j as usize]), p);
            if n.dot(viewpoint - p) < 0.0 { -n } else { n }
        })
        .collect();
    cloud.normals = normals;
}

/// The least-variance direction of points (in f64, centred on their mean).
fn pca_normal(points: impl Iterator<Item = Vec3> + Clone, origin: Vec3) -> Vec3 {
    let o = origin.as_dvec3();
    let mut count = 0.0;
    let mut sum = DVec3::ZERO;
    for p in points.clone() {
        sum += p.as_dvec3() - o;
        count += 1.0;
    }
    let mean = sum / count;
    let (mut xx, mut xy, mut xz, mut yy, mut yz, mut zz) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for p in points {
        let d = p.as_dvec3() - o - mean;
        xx += d.x * d.x;
        xy += d.x * d.y;
        xz += d.x * d.z;
        yy += d.y * d.y;
        yz += d.y * d.z;
        zz += d.z * d.z;
    }
    let cov = DMat3::from_cols(DVec3::new(xx, xy, xz), DVec3::new(xy, yy, yz), DVec3::new(xz, yz, zz));
    let eig = DSymmetricEigen3::new(cov);
    eig.eigenvectors.x_axis.normalize_or_zero().as_vec3()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plane_normals_face_the_viewpoint() {
        let mut cloud = PointCloud::new();
        for i in 0..30 {
            for j in 0..30 {
                cloud.points.push(Vec3::new(i as f32 * 0.002, j as f32 * 0.002, 0.1));
                cloud.pixels.push((i * 30 + j) as u32);
            }
        }
        estimate_normals(&mut cloud, &NormalOptions::default(), Vec3::new(0.0, 0.0, 1.0));
        for n in &cloud.normals {
            assert!((*n - Vec3::Z).length() < 1e-4, "{n}");
        }
        estimate_normals(&mut cloud, &NormalOptions::default(), Vec3::new(0.0, 0.0, -1.0));
        assert!((cloud.normals[0] + Vec3::Z).length() < 1e-4);
    }
}
