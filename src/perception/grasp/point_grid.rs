//! A uniform grid over a point set: the points of any box found by visiting only the cells
//! it overlaps (model-free collision checks, label matching).

use crate::geometry::Aabb;
use crate::math::Vec3;
use crate::sensor::voxel::{CellMap, cell_key, cell_of, pack_cell};

/// Points sorted by grid cell, with each cell's run.
#[derive(Clone, Debug, Default)]
pub struct PointGrid {
    inv_cell: f32,
    /// Indices into the source points, cell by cell.
    order: Vec<u32>,
    cells: CellMap<(u32, u32)>,
}

impl PointGrid {
    /// A grid of cells `cell_m` wide over `points`.
    pub fn new(points: &[Vec3], cell_m: f32) -> Self {
        let inv_cell = 1.0 / cell_m.max(1e-6);
        let mut keyed: Vec<(u64, u32)> =
            points.iter().enumerate().map(|(i, p)| (cell_key(*p, inv_cell), i as u32)).collect();
        keyed.sort_unstable();
        let mut cells = CellMap::with_capacity_and_hasher(keyed.len() / 4 + 1, Default::default());
        let mut start = 0;
        while start < keyed.len() {
            let mut end = start;
            while end < keyed.len() && keyed[end].0 == keyed[start].0 {
                end += 1;
            }
            cells.insert(keyed[start].0, (start as u32, end as u32));
            start = end;
        }
        Self { inv_cell, order: keyed.into_iter().map(|(_, i)| i).collect(), cells }
    }

    /// Calls `f` with the index of every point in a cell that overlaps `bounds` (a superset of
    /// the points inside it); stops early and returns true as soon as `f` does.
    pub fn any_near(&self, bounds: &Aabb, mut f: impl FnMut(u32) -> bool) -> bool {
        if self.order.is_empty() {
            return false;
        }
        let lo = cell_of(bounds.min, self.inv_cell);
        let hi = cell_of(bounds.max, self.inv_cell);
        let cells = (hi[0] - lo[0] + 1) as i64 * (hi[1] - lo[1] + 1) as i64 * (hi[2] - lo[2] + 1) as i64;
        if cells > self.cells.len() as i64 {
            // A box larger than the cloud: visit the occupied cells instead of the empty ones.
            return self.cells.iter().any(|(_, &(s, e))| self.order[s as usize..e as usize].iter().any(|&i| f(i)));
        }
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                for x in lo[0]..=hi[0] {
                    if let Some(&(s, e)) = self.cells.get(&pack_cell([x, y, z]))
                        && self.order[s as usize..e as usize].iter().any(|&i| f(i))
                    {
                        return true;
                    }
                }
            }
        }
        false
    }

    /// Calls `f` with the index of every point in the cells that overlap `bounds`.
    pub fn for_each_near(&self, bounds: &Aabb, mut f: impl FnMut(u32)) {
        self.any_near(bounds, |i| {
            f(i);
            false
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_the_points_of_a_box() {
        let points: Vec<Vec3> = (0..100).map(|i| Vec3::new(0.01 * i as f32, 0.0, 0.0)).collect();
        let grid = PointGrid::new(&points, 0.02);
        let mut near = Vec::new();
        grid.for_each_near(&Aabb { min: Vec3::new(0.305, -0.01, -0.01), max: Vec3::new(0.395, 0.01, 0.01) }, |i| {
            near.push(i)
        });
        for i in 31..=39 {
            assert!(near.contains(&i), "{i} {near:?}");
        }
        assert!(near.len() < 20);
        let huge = Aabb { min: Vec3::splat(-10.0), max: Vec3::splat(10.0) };
        let mut all = 0;
        grid.for_each_near(&huge, |_| all += 1);
        assert_eq!(all, 100);
    }
}
