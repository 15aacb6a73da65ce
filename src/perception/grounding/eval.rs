//! The metrics of the paper's Table 1 on a data-set split: TD (the share of expressions whose
//! box has IoU >= 0.5 with the true box), OS (the mean IoU of the predicted mask with the true
//! mask), broken down by expression kind and by the target's catalogue split; the model's
//! parameters and its CPU latency for one image and instruction.
//!
//! The final mask and box are those a trial uses ([`super::component::peak_component`]: the
//! component of positive logits around the strongest pixel and its bounding box; the box
//! head's box when no logit is positive). The box head's own TD is reported beside.

use std::collections::BTreeMap;
use std::time::Instant;

use candle_core::{Device, Tensor};
use serde::{Deserialize, Serialize};

use super::batch::{ClassMap, make_batch};
use super::component::peak_component;
use super::model::GroundingModel;
use super::tokenizer::TextTokenizer;
use crate::dataset::grounding::GroundingSplit;

/// IoU of two boxes `[x0, y0, x1, y1]`.
pub fn box_iou(a: [f32; 4], b: [f32; 4]) -> f32 {
    let iw = (a[2].min(b[2]) - a[0].max(b[0])).max(0.0);
    let ih = (a[3].min(b[3]) - a[1].max(b[1])).max(0.0);
    let inter = iw * ih;
    let area = |x: [f32; 4]| (x[2] - x[0]).max(0.0) * (x[3] - x[1]).max(0.0);
    let union = area(a) + area(b) - inter;
    if union <= 0.0 { 0.0 } else { inter / union }
}

/// IoU of a predicted mask (logits > 0) with a true one (> 0.5); 1 when both are empty.
pub fn mask_iou(logits: &[f32], truth: &[f32]) -> f32 {
    let (mut inter, mut union) = (0u32, 0u32);
    for (&l, &t) in logits.iter().zip(truth) {
        let (p, t) = (l > 0.0, t > 0.5);
        inter += (p && t) as u32;
        union += (p || t) as u32;
    }
    if union == 0 { 1.0 } else { inter as f32 / union as f32 }
}

/// IoU of a predicted boolean mask with a true one (> 0.5); 1 when both are empty.
pub fn mask_iou_bool(mask: &[bool], truth: &[f32]) -> f32 {
    let (mut inter, mut union) = (0u32, 0u32);
    for (&p, &t) in mask.iter().zip(truth) {
        let t = t > 0.5;
        inter += (p && t) as u32;
        union += (p || t) as u32;
    }
    if union == 0 { 1.0 } else { inter as f32 / union as f32 }
}

/// Counts and sums of one group of expressions.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Tally {
    /// Expressions.
    pub n: usize,
    /// Box accuracy at IoU >= 0.5, percent.
    pub td: f64,
    /// Mean mask IoU, percent.
    pub os: f64,
    /// Box accuracy at IoU >= 0.5 of the box head's box instead of the final (mask) box,
    /// percent (the paper's detection head alone).
    pub td_box_head: f64,
    /// Mean IoU of the whole thresholded mask (logits > 0) before keeping the peak's
    /// component, percent.
    pub os_raw: f64,
    #[serde(skip)]
    hits: usize,
    #[serde(skip)]
    head_hits: usize,
    #[serde(skip)]
    raw_iou_sum: f64,
    #[serde(skip)]
    iou_sum: f64,
}

impl Tally {
    fn add(&mut self, s: &Scored) {
        self.n += 1;
        self.hits += s.hit as usize;
        self.head_hits += s.head_hit as usize;
        self.iou_sum += s.iou as f64;
        self.raw_iou_sum += s.raw_iou as f64;
        self.td = 100.0 * self.hits as f64 / self.n as f64;
        self.td_box_head = 100.0 * self.head_hits as f64 / self.n as f64;
        self.os = 100.0 * self.iou_sum / self.n as f64;
        self.os_raw = 100.0 * self.raw_iou_sum / self.n as f64;
    }
}

/// One expression's scores.
struct Scored {
    hit: bool,
    head_hit: bool,
    iou: f32,
    raw_iou: f32,
}

/// The metrics of one split.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SplitMetrics {
    /// All expressions.
    pub all: Tally,
    /// By expression kind.
    pub by_kind: BTreeMap<String, Tally>,
    /// By the target's catalogue split (paper, train, similar, novel).
    pub by_object_split: BTreeMap<String, Tally>,
    /// By whether the phrasing is held out.
    pub by_phrasing: BTreeMap<String, Tally>,
}

/// Evaluates the first `limit` expressions of a split (all when `None`).
pub fn evaluate(
    model: &GroundingModel,
    tokenizer: &TextTokenizer,
    classes: &ClassMap,
    split: &GroundingSplit,
    limit: Option<usize>,
    batch: usize,
) -> anyhow::Result<SplitMetrics> {
    let n = limit.unwrap_or(usize::MAX).min(split.expressions.len());
    let dev = Device::Cpu;
    let cfg = model.config();
    let mut m = SplitMetrics::default();
    let (w, h) = (cfg.image_width as f32, cfg.image_height as f32);
    for first in (0..n).step_by(batch.max(1)) {
        let idx: Vec<usize> = (first..(first + batch).min(n)).collect();
        let b = make_batch(split, &idx, tokenizer, classes, cfg, &dev)?;
        let out = model.forward(&b.images, &b.ids, &b.valid)?;
        let boxes: Vec<Vec<f32>> = out.boxes.to_vec2()?;
        let logits: Vec<Vec<f32>> = out.mask_logits.flatten_from(1)?.to_vec2()?;
        let truth: Vec<Vec<f32>> = b.targets.masks.flatten_from(1)?.to_vec2()?;
        let true_boxes: Vec<Vec<f32>> = b.targets.boxes.to_vec2()?;
        for (k, &i) in idx.iter().enumerate() {
            let e = &split.expressions[i];
            let scale = |v: &[f32]| [v[0] * w, v[1] * h, v[2] * w, v[3] * h];
            let truth_box = scale(&true_boxes[k]);
            let head_box = scale(&boxes[k]);
            let component = peak_component(&logits[k], cfg.image_width);
            let (final_box, iou) = match &component {
                Some(c) => (c.box_px, mask_iou_bool(&c.mask, &truth[k])),
                None => (head_box, mask_iou(&logits[k], &truth[k])),
            };
            let s = Scored {
                hit: box_iou(final_box, truth_box) >= 0.5,
                head_hit: box_iou(head_box, truth_box) >= 0.5,
                iou,
                raw_iou: mask_iou(&logits[k], &truth[k]),
            };
            m.all.add(&s);
            m.by_kind.entry(e.kind.name().to_string()).or_default().add(&s);
            m.by_object_split.entry(e.object_split.clone()).or_default().add(&s);
            let phrasing = if e.held_out_phrasing { "held_out" } else { "seen" };
            m.by_phrasing.entry(phrasing.to_string()).or_default().add(&s);
        }
    }
    Ok(m)
}

/// Parameters of the model (count) in a var map or tensor list.
pub fn parameter_count(tensors: &[Tensor]) -> usize {
    tensors.iter().map(|t| t.elem_count()).sum()
}

/// Median wall time in ms of tokenizing one instruction and running the model on one image
/// of the input size (`runs` timed runs after 3 warm-up runs).
pub fn latency_ms(
    model: &GroundingModel,
    tokenizer: &TextTokenizer,
    image: &[u8],
    text: &str,
    runs: usize,
) -> anyhow::Result<f64> {
    let cfg = model.config();
    let dev = Device::Cpu;
    let mut times = Vec::with_capacity(runs);
    for r in 0..runs + 3 {
        let start = Instant::now();
        let img =
            Tensor::from_vec(super::preprocess::normalise_chw(image), (1, 3, cfg.image_height, cfg.image_width), &dev)?;
        let (ids, valid) = tokenizer.batch(&[text], &dev)?;
        let out = model.forward(&img, &ids, &valid)?;
        let _ = out.mask_logits.flatten_all()?.to_vec1::<f32>()?;
        if r >= 3 {
            times.push(start.elapsed().as_secs_f64() * 1e3);
        }
    }
    times.sort_by(f64::total_cmp);
    Ok(times[times.len() / 2])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ious_of_simple_cases() {
        assert!((box_iou([0.0, 0.0, 2.0, 2.0], [1.0, 0.0, 3.0, 2.0]) - 1.0 / 3.0).abs() < 1e-6);
        assert_eq!(box_iou([0.0, 0.0, 1.0, 1.0], [2.0, 2.0, 3.0, 3.0]), 0.0);
        assert!((mask_iou(&[1.0, 1.0, -1.0, -1.0], &[1.0, 0.0, 0.0, 0.0]) - 0.5).abs() < 1e-6);
        assert_eq!(mask_iou(&[-1.0], &[0.0]), 1.0);
        assert!((mask_iou_bool(&[true, true, false, false], &[1.0, 0.0, 0.0, 0.0]) - 0.5).abs() < 1e-6);
    }
}
