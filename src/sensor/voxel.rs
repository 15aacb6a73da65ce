//! Voxel-grid downsampling of a point cloud: one point per occupied voxel, deterministic order.

use crate::math::Vec3;

use super::PointCloud;

/// The voxel cell of a point, packed in 63 bits (21 bits a coordinate: cells of 1 mm reach
/// about +-1 km).
#[inline]
pub(crate) fn cell_key(p: Vec3, inv_cell: f32) -> u64 {
    const OFFSET: i64 = 1 << 20;
    let c = (p * inv_cell).floor();
    let pack = |v: f32| ((v as i64 + OFFSET).clamp(0, (1 << 21) - 1)) as u64;
    (pack(c.x) << 42) | (pack(c.y) << 21) | pack(c.z)
}

/// One point per voxel of edge `voxel_m`: the mean of the voxel's points (and of their colours;
/// normals are averaged and renormalised). The pixel kept is that of the source point nearest
/// to the mean. Points come out ordered by voxel, so the result does not depend on threads or
/// on hash seeds.
///
/// ```
/// use graspbench::math::Vec3;
/// use graspbench::sensor::{PointCloud, voxel_downsample};
/// let cloud = PointCloud {
///     points: vec![Vec3::new(0.001, 0.0, 0.0), Vec3::new(0.003, 0.0, 0.0), Vec3::new(0.02, 0.0, 0.0)],
///     pixels: vec![0, 1, 2],
///     ..Default::default()
/// };
/// let down = voxel_downsample(&cloud, 0.005);
/// assert_eq!(down.len(), 2);
/// assert!((down.points[0].x - 0.002).abs() < 1e-6);
/// ```
pub fn voxel_downsample(cloud: &PointCloud, voxel_m: f32) -> PointCloud {
    assert!(voxel_m > 0.0, "voxel size must be positive");
    let inv = 1.0 / voxel_m;
    let mut order: Vec<(u64, u32)> =
        cloud.points.iter().enumerate().map(|(i, p)| (cell_key(*p, inv), i as u32)).collect();
    order.sort_unstable();
    let has_colors = cloud.colors.len() == cloud.len();
    let has_normals = cloud.normals.len() == cloud.len();
    let mut out = PointCloud::new();
    let mut start = 0;
    while start < order.len() {
        let key = order[start].0;
        let mut end = start;
        while end < order.len() && order[end].0 == key {
            end += 1;
        }
        let run = &order[start..end];
        let inv_n = 1.0 / run.len() as f32;
        let mean = run.iter().map(|&(_, i)| cloud.points[i as usize]).sum::<Vec3>() * inv_n;
        let nearest = run
            .iter()
            .min_by(|a, b| {
                let da = (cloud.points[a.1 as usize] - mean).length_squared();
                let db = (cloud.points[b.1 as usize] - mean).length_squared();
                da.total_cmp(&db).then(a.1.cmp(&b.1))
            })
            .map(|&(_, i)| i as usize)
            .unwrap_or(0);
        out.points.push(mean);
        out.pixels.push(cloud.pixels.get(nearest).copied().unwrap_or(0));
        if has_colors {
            let mut sum = [0u32; 3];
            for &(_, i) in run {
                for (s, c) in sum.iter_mut().zip(cloud.colors[i as usize]) {
                    *s += c as u32;
                }
            }
            let n = run.len() as u32;
            out.colors.push(sum.map(|s| ((s + n / 2) / n) as u8));
        }
        if has_normals {
            let n: Vec3 = run.iter().map(|&(_, i)| cloud.normals[i as usize]).sum();
            out.normals.push(n.normalize_or_zero());
        }
        start = end;
    }
    out
}
