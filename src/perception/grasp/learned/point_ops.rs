//! PointNet++'s index operations on point sets: farthest-point sampling, ball query, and the
//! k nearest neighbours with inverse-distance weights (the paper's equations 1-2) that carry
//! features from a sparse set back to a dense one.
//!
//! They choose indices, so they pass no gradient; the model gathers features with them.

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
    let mut chosen = Vec::with_capacity(count);
    let mut nearest_sq = vec![f32::INFINITY; n];
    let mut current = first.min(n - 1);
    for _ in 0..count.min(n) {
        chosen.push(current as u32);
        let c = points[current];
        let mut best = (f32::NEG_INFINITY, 0usize);
        for (i, p) in points.iter().enumerate() {
            let d = (*p - c).length_squared();
            let m = &mut nearest_sq[i];
            if d < *m {
                *m = d;
            }
            if *m > best.0 {
                best = (*m, i);
            }
        }
        current = best.1;
    }
    while chosen.len() < count {
        chosen.push(chosen[0]);
    }
    chosen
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
    let mut idx = Vec::with_capacity(queries.len() * k);
    let mut w = Vec::with_capacity(queries.len() * k);
    let mut best: Vec<(f32, u32)> = Vec::with_capacity(k + 1);
    for q in queries {
        best.clear();
        for (i, p) in known.iter().enumerate() {
            let d = (*p - *q).length_squared();
            if best.len() < k || d < best[best.len() - 1].0 {
                let at = best.partition_point(|(bd, _)| *bd <= d);
                best.insert(at, (d, i as u32));
                best.truncate(k);
            }
        }
        let inv: Vec<f32> = best.iter().map(|(d, _)| d.sqrt().max(1e-8).powf(-power)).collect();
        let sum: f32 = inv.iter().sum();
        for ((_, i), v) in best.iter().zip(&inv) {
            idx.push(*i);
            w.push(v / sum);
        }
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
        let known = cloud(60, 3);
        let queries = cloud(20, 4);
        let (idx, w) = interpolation_weights(&known, &queries, 3, 2.0);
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
        let (_, w) = interpolation_weights(&known, &known[..1], 3, 2.0);
        assert!(w[0] > 0.999, "a coincident point takes the weight");
    }
}
