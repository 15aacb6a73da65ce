//! Voxel-grid downsampling of a point cloud: one point per occupied voxel, deterministic order.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use crate::math::Vec3;

use super::PointCloud;
use super::raster::fast_floor;

/// The integer cell of a point in a grid of cells `1 / inv_cell` wide.
#[inline(always)]
pub(crate) fn cell_of(p: Vec3, inv_cell: f32) -> [i32; 3] {
    let q = p * inv_cell;
    [fast_floor(q.x), fast_floor(q.y), fast_floor(q.z)]
}

/// A cell packed in 63 bits (21 bits a coordinate: cells of 1 mm reach about +-1 km).
#[inline(always)]
pub(crate) fn pack_cell(c: [i32; 3]) -> u64 {
    const OFFSET: i64 = 1 << 20;
    let pack = |v: i32| ((v as i64 + OFFSET).clamp(0, (1 << 21) - 1)) as u64;
    (pack(c[0]) << 42) | (pack(c[1]) << 21) | pack(c[2])
}

/// The packed voxel cell of a point.
#[inline(always)]
pub(crate) fn cell_key(p: Vec3, inv_cell: f32) -> u64 {
    pack_cell(cell_of(p, inv_cell))
}

/// A hasher for the packed cell keys: one multiply and a rotation (keys are already well
/// spread; std's SipHash would cost more than the rest of a grid lookup). Fixed, so iteration
/// order is the same in every run.
#[derive(Clone, Copy, Default)]
pub(crate) struct CellHasher(u64);

impl Hasher for CellHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(b as u64);
        }
    }

    #[inline(always)]
    fn write_u64(&mut self, key: u64) {
        self.0 = (self.0 ^ key).wrapping_mul(0x9E37_79B9_7F4A_7C15).rotate_left(29);
    }
}

/// A map keyed by [`cell_key`].
pub(crate) type CellMap<V> = HashMap<u64, V, BuildHasherDefault<CellHasher>>;

/// One point per voxel of edge `voxel_m`: the mean of the voxel's points (and of their colours;
/// normals are averaged and renormalised). The pixel kept is that of the source point nearest
/// to the mean (the lowest index on ties). Points come out ordered by voxel, so the result does
/// not depend on threads or on hash order.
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
    let has_colors = cloud.colors.len() == cloud.len();
    let has_normals = cloud.normals.len() == cloud.len();
    // Pass 1: the voxel of every point, and per-voxel sums.
    let mut index: CellMap<u32> = CellMap::with_capacity_and_hasher(cloud.len() / 8 + 16, Default::default());
    let mut keys: Vec<u64> = Vec::new();
    let mut sums: Vec<(Vec3, u32)> = Vec::new();
    let mut voxel_of = Vec::with_capacity(cloud.len());
    for p in &cloud.points {
        let key = cell_key(*p, inv);
        let v = *index.entry(key).or_insert_with(|| {
            keys.push(key);
            sums.push((Vec3::ZERO, 0));
            (keys.len() - 1) as u32
        });
        let s = &mut sums[v as usize];
        s.0 += *p;
        s.1 += 1;
        voxel_of.push(v);
    }
    let means: Vec<Vec3> = sums.iter().map(|(s, n)| *s / *n as f32).collect();
    // Pass 2: the source point nearest to each mean, colour and normal sums.
    let mut nearest = vec![(f32::INFINITY, u32::MAX); keys.len()];
    let mut colors = vec![[0u32; 3]; if has_colors { keys.len() } else { 0 }];
    let mut normals = vec![Vec3::ZERO; if has_normals { keys.len() } else { 0 }];
    for (i, (&v, p)) in voxel_of.iter().zip(&cloud.points).enumerate() {
        let v = v as usize;
        let d = (*p - means[v]).length_squared();
        if d < nearest[v].0 {
            nearest[v] = (d, i as u32);
        }
        if has_colors {
            for (s, c) in colors[v].iter_mut().zip(cloud.colors[i]) {
                *s += c as u32;
            }
        }
        if has_normals {
            normals[v] += cloud.normals[i];
        }
    }
    // Out in voxel-key order.
    let mut order: Vec<u32> = (0..keys.len() as u32).collect();
    order.sort_unstable_by_key(|&v| keys[v as usize]);
    let mut out = PointCloud::new();
    for v in order {
        let v = v as usize;
        out.points.push(means[v]);
        out.pixels.push(cloud.pixels.get(nearest[v].1 as usize).copied().unwrap_or(0));
        if has_colors {
            let n = sums[v].1;
            out.colors.push(colors[v].map(|s| ((s + n / 2) / n) as u8));
        }
        if has_normals {
            out.normals.push(normals[v].normalize_or_zero());
        }
    }
    out
}
