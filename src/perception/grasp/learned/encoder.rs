//! The point-cloud encoder of the paper's section 3.3: two PointNet++ set abstractions
//! (farthest-point sampling, ball grouping, shared MLP, max pooling), a transformer block on
//! the coarse set, multi-scale fusion back to every point (inverse-distance-weighted
//! interpolation, equations 1-2), and the DSN-style segmentation branch: a foreground logit
//! and an offset to the object's centre per point, predicted on the first abstraction's
//! centres and interpolated back to the points the same way.

use candle_core::{Device, Module, Result, Tensor};
use candle_nn::VarBuilder;

use super::config::GraspNetConfig;
use super::group_reduce::group_sum;
use super::layers::{SharedMlp, TransformerBlock};
use super::point_ops::{ball_query, farthest_point_sample, interpolation_weights};
use crate::math::Vec3;
use crate::perception::grasp::point_grid::PointGrid;

/// The power of the inverse-distance weights (equation 2's p).
pub const IDW_POWER: f32 = 2.0;
/// Known points each interpolated point takes its features from (equation 1's k).
pub const IDW_NEIGHBOURS: usize = 3;
/// Scale of coordinates fed to the networks (metres to about unit range on a table top).
pub const COORD_SCALE: f64 = 5.0;

/// What the encoder gives for one cloud: the segmentation of every point, and what the
/// features of any point are made from (the heads need them at the seeds alone:
/// [`Encoder::features_at`] computes those rows and no others, the same numbers as the
/// whole cloud's features at those rows).
pub struct Encoded {
    /// Per-point foreground logits `[N]`.
    pub foreground_logit: Tensor,
    /// Per-point offsets to the object's centre `[N, 3]`, metres.
    pub centre_offset_m: Tensor,
    /// The first abstraction's centres.
    centres1: Vec<Vec3>,
    /// Their fused features `[sa1_centres, width]`.
    features1: Tensor,
}

/// The encoder and the segmentation branch.
pub struct Encoder {
    cfg: GraspNetConfig,
    sa1: SharedMlp,
    sa2: SharedMlp,
    transformer: TransformerBlock,
    fuse1: SharedMlp,
    fuse0: SharedMlp,
    segmentation: SharedMlp,
}

/// Row indices as a u32 tensor.
pub fn index_tensor(idx: &[u32], device: &Device) -> Result<Tensor> {
    Tensor::from_slice(idx, idx.len(), device)
}

/// Points as a `[N, 3]` tensor.
pub fn points_tensor(points: &[Vec3], device: &Device) -> Result<Tensor> {
    let flat: Vec<f32> = points.iter().flat_map(|p| p.to_array()).collect();
    Tensor::from_vec(flat, (points.len(), 3), device)
}

/// `features` `[M, C]` of `known` points carried to `queries` by inverse-distance weights.
pub fn interpolate(known: &[Vec3], features: &Tensor, queries: &[Vec3]) -> Result<Tensor> {
    let (idx, w) = interpolation_weights(known, queries, IDW_NEIGHBOURS, IDW_POWER);
    let device = features.device();
    let c = features.dim(1)?;
    let gathered =
        features.index_select(&index_tensor(&idx, device)?, 0)?.reshape((queries.len(), IDW_NEIGHBOURS, c))?;
    let w = Tensor::from_vec(w, (queries.len(), IDW_NEIGHBOURS, 1), device)?;
    group_sum(&gathered.broadcast_mul(&w)?)
}

/// A ball grouping: each centre's neighbours' offsets over the radius `[M * k, 3]`.
fn grouped_offsets(points: &[Vec3], centres: &[Vec3], idx: &[u32], k: usize, radius_m: f32) -> Vec<f32> {
    let mut out = Vec::with_capacity(idx.len() * 3);
    for (c, row) in centres.iter().zip(idx.chunks(k)) {
        for &i in row {
            out.extend(((points[i as usize] - *c) / radius_m).to_array());
        }
    }
    out
}

impl Encoder {
    /// The encoder of `cfg` under `vb`.
    pub fn new(cfg: &GraspNetConfig, vb: VarBuilder) -> Result<Self> {
        let w = cfg.width;
        let h = w / 2;
        Ok(Self {
            cfg: cfg.clone(),
            sa1: SharedMlp::new(&[3, h / 2, h / 2, h], true, vb.pp("sa1"))?,
            sa2: SharedMlp::new(&[h + 3, h, w, w], true, vb.pp("sa2"))?,
            transformer: TransformerBlock::new(w, cfg.heads, vb.pp("transformer"))?,
            fuse1: SharedMlp::new(&[w + h, w, w], true, vb.pp("fuse1"))?,
            fuse0: SharedMlp::new(&[w + 3, w, w], true, vb.pp("fuse0"))?,
            segmentation: SharedMlp::new(&[w, h, 4], false, vb.pp("segmentation"))?,
        })
    }

    /// Encodes `points` (world frame, metres, centred on the cloud: see
    /// [`super::model::GraspModel`]).
    pub fn forward(&self, points: &[Vec3], device: &Device) -> Result<Encoded> {
        let cfg = &self.cfg;
        let k = cfg.group_points;
        // Set abstraction 1 over the points.
        let idx1 = farthest_point_sample(points, cfg.sa1_centres, 0);
        let centres1: Vec<Vec3> = idx1.iter().map(|&i| points[i as usize]).collect();
        let grid0 = PointGrid::new(points, cfg.sa1_radius_m);
        let g1 = ball_query(points, &grid0, &centres1, cfg.sa1_radius_m, k);
        let off1 =
            Tensor::from_vec(grouped_offsets(points, &centres1, &g1, k, cfg.sa1_radius_m), (g1.len(), 3), device)?;
        let f1 = self.sa1.forward_max_pooled(&off1, k)?;
        // Set abstraction 2 over the first's centres, with their features.
        let idx2 = farthest_point_sample(&centres1, cfg.sa2_centres, 0);
        let centres2: Vec<Vec3> = idx2.iter().map(|&i| centres1[i as usize]).collect();
        let grid1 = PointGrid::new(&centres1, cfg.sa2_radius_m);
        let g2 = ball_query(&centres1, &grid1, &centres2, cfg.sa2_radius_m, k);
        let off2 =
            Tensor::from_vec(grouped_offsets(&centres1, &centres2, &g2, k, cfg.sa2_radius_m), (g2.len(), 3), device)?;
        let feats2 = f1.index_select(&index_tensor(&g2, device)?, 0)?;
        let f2 = self.sa2.forward_max_pooled(&Tensor::cat(&[off2, feats2], 1)?, k)?;
        // The transformer block on the coarse set.
        let xyz2 = (points_tensor(&centres2, device)? * COORD_SCALE)?;
        let f2 = self.transformer.forward(&f2, &xyz2)?;
        // Multi-scale fusion: coarse to the first centres, then to every point.
        let up1 = interpolate(&centres2, &f2, &centres1)?;
        let f1 = self.fuse1.forward(&Tensor::cat(&[f1, up1], 1)?)?;
        // Segmentation on the first centres, interpolated back to every point.
        let seg1 = self.segmentation.forward(&f1)?;
        let seg = interpolate(&centres1, &seg1, points)?;
        Ok(Encoded {
            foreground_logit: seg.narrow(1, 0, 1)?.squeeze(1)?,
            centre_offset_m: (seg.narrow(1, 1, 3)? * 0.1)?,
            centres1,
            features1: f1,
        })
    }

    /// The features `[idx.len(), width]` of the points `idx` of the encoded cloud `points`:
    /// the first centres' features interpolated to them, with their coordinates, through the
    /// last fusion MLP.
    pub fn features_at(&self, encoded: &Encoded, points: &[Vec3], idx: &[u32]) -> Result<Tensor> {
        let device = encoded.features1.device();
        let at: Vec<Vec3> = idx.iter().map(|&i| points[i as usize]).collect();
        let up0 = interpolate(&encoded.centres1, &encoded.features1, &at)?;
        let xyz0 = (points_tensor(&at, device)? * COORD_SCALE)?;
        self.fuse0.forward(&Tensor::cat(&[up0, xyz0], 1)?)
    }
}
