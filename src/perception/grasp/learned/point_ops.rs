//! PointNet++'s index operations on point sets: farthest-point sampling, ball query, and the
//! k nearest neighbours with inverse-distance weights (the paper's equations 1-2) that carry
//! features from a sparse set back to a dense one.
//!
//! They choose indices, so they pass no gradient; the model gathers features with them.

use rayon::prelude::*;

use crate::geometry::Aabb;
use crate::math::Vec3;
use crate::perception::grasp::point_grid::PointGrid;

/// `count` indices of `points` by farthest-point sampling from `first`: each next point is the
/// one farthest from those chosen. Fewer points than `count`: every index, then repeats of
/// the first (so the output always has `count` entries). Ties go to the lowest index.
pub fn farthest_point_sample(points: &[Vec3], count: usize, first: usize) -> Vec<u32> {
    let n = points.len();
    if n == 0 || count == 0 {
        return Vec::new();
    }
    // Coordinates apart (the distance update vectorises), the argmax a second pass.
    let xs: Vec<f32> = points.iter().map(|p| p.x).collect();
    let ys: Vec<f32> = points.iter().map(|p| p.y).collect();
    let zs: Vec<f32> = points.iter().map(|p| p.z).collect();
    let mut chosen = Vec::with_capacity(count);
    let mut nearest_sq = vec![f32::INFINITY; n];
    let mut current = first.min(n - 1);
    for _ in 0..count.min(n) {
        chosen.push(current as u32);
        let c = points[current];
        for (((m, x), y), z) in nearest_sq.iter_mut().zip(&xs).zip(&ys).zip(&zs) {
            let (dx, dy, dz) = (x - c.x, y - c.y, z - c.z);
            *m = m.min(dx * dx + dy * dy + dz * dz);
        }
        current = argmax_first(&nearest_sq);
    }
    while chosen.len() < count {
        chosen.push(chosen[0]);
    }
    chosen
}

/// Grid cell of the neighbour search of the interpolation, metres (a few spacings of the first
/// abstraction's centres on a table top: measured on a paper-table4 cloud, 1.7 ms for 4,096
/// queries against 2 cm cells' 4.7 and the full scan's 6-8).
const IDW_CELL_M: f32 = 0.06;

/// The index of the largest value, the lowest index among equal ones (NaN never wins). Eight
/// lanes kept apart so that the comparisons vectorise, then the lanes merged.
pub(crate) fn argmax_first(values: &[f32]) -> usize {
    const LANES: usize = 8;
    let mut best = [f32::NEG_INFINITY; LANES];
    let mut at = [0u32; LANES];
    let chunks = values.chunks_exact(LANES);
    let tail = chunks.remainder();
    for (c, chunk) in chunks.enumerate() {
        for j in 0..LANES {
            let take = chunk[j] > best[j];
            best[j] = if take { chunk[j] } else { best[j] };
            at[j] = if take { (c * LANES + j) as u32 } else { at[j] };
        }
    }
    let base = values.len() - tail.len();
    let mut out = (f32::NEG_INFINITY, 0usize);
    for j in 0..LANES {
        if best[j] > out.0 || (best[j] == out.0 && (at[j] as usize) < out.1) {
            out = (best[j], at[j] as usize);
        }
    }
    for (j, &v) in tail.iter().enumerate() {
        if v > out.0 {
            out = (v, base + j);
        }
    }
    out.1
}

/// For each centre, the indices of up to `k` points of `points` within `radius_m`, in index
/// order, padded to `k` with the first found (PointNet++'s convention; the max pooling that
/// follows is unchanged by repeats). A centre with no point in reach gets its nearest point.
pub fn ball_query(points: &[Vec3], grid: &PointGrid, centres: &[Vec3], radius_m: f32, k: usize) -> Vec<u32> {
    let r2 = radius_m * radius_m;
    let mut out = Vec::with_capacity(centres.len() * k);
    let mut found = Vec::new();
    for c in centres {
        found.clear();
        let bounds = Aabb { min: *c - Vec3::splat(radius_m), max: *c + Vec3::splat(radius_m) };
        grid.for_each_near(&bounds, |i| {
            if (points[i as usize] - *c).length_squared() <= r2 {
                found.push(i);
            }
        });
        found.sort_unstable();
        found.truncate(k);
        if found.is_empty() {
            found.push(nearest(points, *c));
        }
        let first = found[0];
        out.extend_from_slice(&found);
        out.extend(std::iter::repeat_n(first, k - found.len()));
    }
    out
}

fn nearest(points: &[Vec3], c: Vec3) -> u32 {
    let mut best = (f32::INFINITY, 0u32);
    for (i, p) in points.iter().enumerate() {
        let d = (*p - c).length_squared();
        if d < best.0 {
            best = (d, i as u32);
        }
    }
    best.1
}

/// For each query point, its `k` nearest `known` points (nearest first, ties by index) and
/// their normalised inverse-distance weights `w_i = d_i^-p / sum d^-p` (equations 1-2 with
/// power `p`); distances are floored at 1e-8 m so that a coincident point takes all the weight
/// without dividing by zero. `known` must hold at least `k` points.
pub fn interpolation_weights(known: &[Vec3], queries: &[Vec3], k: usize, power: f32) -> (Vec<u32>, Vec<f32>) {
    assert!(known.len() >= k && k > 0, "interpolation needs at least {k} known points, got {}", known.len());
    // Queries are independent: in parallel, in chunks, the chunks' rows in order. Each
    // query's neighbours from a grid over the known points: the box around it grows until it
    // holds `k` points with the k-th no farther than the box's half-size (every point outside
    // is farther), then they are ranked by (distance, index) as a full scan would rank them.
    let grid = PointGrid::new(known, IDW_CELL_M);
    let rows: Vec<(Vec<u32>, Vec<f32>)> = queries
        .par_chunks(256)
        .map(|chunk| {
            let mut idx = Vec::with_capacity(chunk.len() * k);
            let mut w = Vec::with_capacity(chunk.len() * k);
            let mut near: Vec<(f32, u32)> = Vec::new();
            for q in chunk {
                let mut half = IDW_CELL_M;
                loop {
                    near.clear();
                    let bounds = Aabb { min: *q - Vec3::splat(half), max: *q + Vec3::splat(half) };
                    grid.for_each_near(&bounds, |i| near.push(((known[i as usize] - *q).length_squared(), i)));
                    if near.len() >= k {
                        near.select_nth_unstable_by(k - 1, |a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                        if near[k - 1].0 <= half * half || near.len() == known.len() {
                            break;
                        }
                    } else if near.len() == known.len() {
                        break;
                    }
                    half *= 2.0;
                }
                let best = &mut near[..k];
                best.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                let inv: Vec<f32> = best.iter().map(|(d, _)| d.sqrt().max(1e-8).powf(-power)).collect();
                let sum: f32 = inv.iter().sum();
                for ((_, i), v) in best.iter().zip(&inv) {
                    idx.push(*i);
                    w.push(v / sum);
                }
            }
            (idx, w)
        })
        .collect();
    let (mut idx, mut w) = (Vec::with_capacity(queries.len() * k), Vec::with_capacity(queries.len() * k));
    for (i, v) in rows {
        idx.extend(i);
        w.extend(v);
    }
    (idx, w)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::{Stream, trial_rng};
    use rand::RngExt;

    fn cloud(n: usize, seed: u64) -> Vec<Vec3> {
        let mut rng = trial_rng(seed, 0, Stream::Perception);
        (0..n)
            .map(|_| Vec3::new(rng.random_range(-0.2..0.2), rng.random_range(-0.2..0.2), rng.random_range(0.0..0.1)))
            .collect()
    }

    #[test]
    fn farthest_point_sampling_matches_the_definition() {
        let pts = cloud(300, 1);
        let got = farthest_point_sample(&pts, 40, 0);
        // Brute force: recompute every point's distance to the chosen set at each step.
        let mut want = vec![0u32];
        while want.len() < 40 {
            let far = (0..pts.len())
                .map(|i| {
                    let d = want.iter().map(|&c| (pts[i] - pts[c as usize]).length_squared()).fold(f32::MAX, f32::min);
                    (d, i)
                })
                .fold((f32::MIN, 0), |b, x| if x.0 > b.0 { x } else { b });
            want.push(far.1 as u32);
        }
        assert_eq!(got, want);
        let few = farthest_point_sample(&pts[..3], 5, 0);
        assert_eq!(few.len(), 5);
        assert_eq!(&few[3..], &[few[0], few[0]]);
    }

    #[test]
    fn ball_query_matches_brute_force() {
        let pts = cloud(500, 2);
        let grid = PointGrid::new(&pts, 0.03);
        let centres: Vec<Vec3> = pts.iter().step_by(25).copied().chain([Vec3::new(5.0, 5.0, 5.0)]).collect();
        let (r, k) = (0.05, 8);
        let got = ball_query(&pts, &grid, &centres, r, k);
        assert_eq!(got.len(), centres.len() * k);
        for (c, row) in centres.iter().zip(got.chunks(k)) {
            let mut within: Vec<u32> =
                (0..pts.len() as u32).filter(|&i| (pts[i as usize] - *c).length() <= r).take(k).collect();
            if within.is_empty() {
                within.push(nearest(&pts, *c));
            }
            let first = within[0];
            within.resize(k, first);
            assert_eq!(row, &within[..]);
        }
    }

    #[test]
    fn interpolation_weights_are_inverse_distance_and_sum_to_one() {
        // Sparse (the search box grows several times) and dense (the first box holds them).
        for (n, m) in [(60, 20), (1500, 400)] {
            check_against_brute_force(&cloud(n, 3), &cloud(m, 4));
        }
        let known = cloud(60, 3);
        let (_, w) = interpolation_weights(&known, &known[..1], 3, 2.0);
        assert!(w[0] > 0.999, "a coincident point takes the weight");
    }

    fn check_against_brute_force(known: &[Vec3], queries: &[Vec3]) {
        let (idx, w) = interpolation_weights(known, queries, 3, 2.0);
        for (q, (ii, ww)) in queries.iter().zip(idx.chunks(3).zip(w.chunks(3))) {
            let mut all: Vec<(f32, u32)> =
                known.iter().enumerate().map(|(i, p)| ((*p - *q).length_squared(), i as u32)).collect();
            all.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            assert_eq!(ii, &[all[0].1, all[1].1, all[2].1]);
            assert!((ww.iter().sum::<f32>() - 1.0).abs() < 1e-5);
            let d0 = all[0].0.sqrt();
            let d1 = all[1].0.sqrt();
            assert!((ww[0] / ww[1] - (d1 / d0).powi(2)).abs() < 1e-3 * ww[0] / ww[1]);
        }
    }
}
