//! Scale-balanced seed sampling (Scale-Balanced-Grasp, as the paper uses it): the points are
//! split into objects and every object gets the same share of the seeds, chosen by
//! farthest-point sampling within it, so that small objects are not drowned by large ones.
//! At test time the objects come from the segmentation branch (foreground points grouped by
//! their predicted centres); in training from the labels.

use super::point_ops::farthest_point_sample;
use crate::math::Vec3;

/// Predicted centres closer than this are one object, metres.
pub const CENTRE_LINK_M: f32 = 0.03;
/// Clusters with fewer points are noise and get no seeds.
pub const MIN_CLUSTER_POINTS: usize = 10;

/// `count` seeds spread evenly over `groups` (each a list of point indices), by farthest-point
/// sampling inside each; groups take `count / groups` each and the first `count % groups`
/// one more. No groups: farthest-point sampling over all `points`.
pub fn balanced_seeds(points: &[Vec3], groups: &[Vec<u32>], count: usize) -> Vec<u32> {
    if groups.is_empty() {
        return farthest_point_sample(points, count, 0);
    }
    let mut out = Vec::with_capacity(count);
    let per = count / groups.len();
    let extra = count % groups.len();
    for (g, members) in groups.iter().enumerate() {
        let want = per + (g < extra) as usize;
        let local: Vec<Vec3> = members.iter().map(|&i| points[i as usize]).collect();
        out.extend(farthest_point_sample(&local, want, 0).into_iter().map(|j| members[j as usize]));
    }
    out
}

/// Objects from the segmentation: foreground points (`foreground[i]`) linked when their
/// predicted centres (`centres[i]`) lie within [`CENTRE_LINK_M`] of a cluster's first centre,
/// in index order; small clusters dropped.
pub fn cluster_by_centre(foreground: &[bool], centres: &[Vec3]) -> Vec<Vec<u32>> {
    let mut label = vec![usize::MAX; centres.len()];
    let mut clusters: Vec<Vec<u32>> = Vec::new();
    let r2 = CENTRE_LINK_M * CENTRE_LINK_M;
    for i in 0..centres.len() {
        if !foreground[i] || label[i] != usize::MAX {
            continue;
        }
        let c = centres[i];
        let id = clusters.len();
        let mut members = Vec::new();
        for j in i..centres.len() {
            if foreground[j] && label[j] == usize::MAX && (centres[j] - c).length_squared() <= r2 {
                label[j] = id;
                members.push(j as u32);
            }
        }
        clusters.push(members);
    }
    clusters.retain(|c| c.len() >= MIN_CLUSTER_POINTS);
    clusters
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_small_object_gets_as_many_seeds_as_a_large_one() {
        // 400 points of a large object and 40 of a small one, far apart.
        let mut pts: Vec<Vec3> =
            (0..400).map(|i| Vec3::new((i % 20) as f32 * 0.01, (i / 20) as f32 * 0.01, 0.0)).collect();
        pts.extend((0..40).map(|i| Vec3::new(1.0 + (i % 5) as f32 * 0.005, (i / 5) as f32 * 0.005, 0.0)));
        let centres: Vec<Vec3> =
            (0..440).map(|i| if i < 400 { Vec3::new(0.1, 0.1, 0.0) } else { Vec3::new(1.01, 0.02, 0.0) }).collect();
        let groups = cluster_by_centre(&vec![true; 440], &centres);
        assert_eq!(groups.len(), 2);
        let seeds = balanced_seeds(&pts, &groups, 20);
        assert_eq!(seeds.iter().filter(|&&i| i >= 400).count(), 10);
        let mut unique = seeds.clone();
        unique.sort_unstable();
        unique.dedup();
        assert_eq!(unique.len(), 20);
    }
}
