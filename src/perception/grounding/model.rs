//! The visual-language grounding model of the paper's section 3.2 (after RefTR): image encoder
//! and text encoder, a six-layer visual-language encoder over both token sets, the query
//! encoder and decoder, and the box and mask heads; plus a token-classification head that only
//! training uses (an auxiliary loss that teaches the image encoder the objects early).

use candle_core::{D, Result, Tensor};
use candle_nn::{Embedding, Linear, Module, VarBuilder, embedding, linear};

use super::attention::padding_bias;
use super::config::GroundingConfig;
use super::heads::{BoxHead, CoarseMap, MaskHead};
use super::image_encoder::ImageEncoder;
use super::query::{QueryDecoder, QueryEncoder};
use super::text_encoder::TextEncoder;
use super::vl_encoder::VlEncoder;

/// What the model gives for a batch.
pub struct GroundingOutput {
    /// Boxes `[x0, y0, x1, y1]` in image fractions, (batch, 4).
    pub boxes: Tensor,
    /// Mask logits, (batch, H, W).
    pub mask_logits: Tensor,
    /// Coarse target logits per visual token, (batch, tokens).
    pub coarse_logits: Tensor,
    /// Object-class logits per first-stage patch of the image encoder, (batch, patches, classes).
    pub token_class_logits: Tensor,
    /// Object-class logits per encoded visual token, (batch, tokens, classes).
    pub visual_class_logits: Tensor,
    /// Object-class logits of the decoded query (the class of the object meant), (batch, classes).
    pub query_class_logits: Tensor,
}

/// The grounding model.
#[derive(Clone, Debug)]
pub struct GroundingModel {
    image: ImageEncoder,
    text: TextEncoder,
    modality: Embedding,
    vl: VlEncoder,
    query_encoder: QueryEncoder,
    query_decoder: QueryDecoder,
    coarse: CoarseMap,
    box_head: BoxHead,
    mask_head: MaskHead,
    token_classes: Linear,
    visual_classes: Linear,
    query_classes: Linear,
    cfg: GroundingConfig,
}

impl GroundingModel {
    /// Loads every part under its name: `image`, `text`, `modality`, `vl`, `query_encoder`,
    /// `query_decoder`, `coarse`, `box_head`, `mask_head`, `token_classes`, `visual_classes`,
    /// `query_classes`.
    pub fn load(vb: VarBuilder, cfg: &GroundingConfig) -> Result<Self> {
        cfg.validate().map_err(candle_core::Error::Msg)?;
        Ok(Self {
            image: ImageEncoder::load(vb.pp("image"), cfg)?,
            text: TextEncoder::load(vb.pp("text"), cfg)?,
            modality: embedding(2, cfg.d_model, vb.pp("modality"))?,
            vl: VlEncoder::load(vb.pp("vl"), cfg)?,
            query_encoder: QueryEncoder::load(vb.pp("query_encoder"), cfg)?,
            query_decoder: QueryDecoder::load(vb.pp("query_decoder"), cfg)?,
            coarse: CoarseMap::load(vb.pp("coarse"), cfg)?,
            box_head: BoxHead::load(vb.pp("box_head"), cfg)?,
            mask_head: MaskHead::load(vb.pp("mask_head"), cfg)?,
            token_classes: linear(cfg.stem_dim, cfg.aux_classes, vb.pp("token_classes"))?,
            visual_classes: linear(cfg.d_model, cfg.aux_classes, vb.pp("visual_classes"))?,
            query_classes: linear(cfg.d_model, cfg.aux_classes, vb.pp("query_classes"))?,
            cfg: cfg.clone(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &GroundingConfig {
        &self.cfg
    }

    /// Runs the model on images (batch, 3, H, W) normalised as
    /// [`super::preprocess::normalise_chw`], token ids (batch, t) and their validity (batch,
    /// t; 1 for a token, 0 for padding).
    pub fn forward(&self, images: &Tensor, ids: &Tensor, valid: &Tensor) -> Result<GroundingOutput> {
        let (b, t) = ids.dims2()?;
        let dev = images.device();
        let features = self.image.forward(images)?;
        let nv = features.tokens.dim(1)?;
        let text_bias = padding_bias(valid)?;
        let text = self.text.forward(ids, &text_bias)?;
        let kinds = self.modality.forward(&Tensor::new(&[0u32, 1], dev)?)?;
        let visual_in = features.tokens.broadcast_add(&kinds.narrow(0, 0, 1)?)?;
        let text_in = text.broadcast_add(&kinds.narrow(0, 1, 1)?)?;
        let joint = Tensor::cat(&[&visual_in, &text_in], 1)?;
        let joint_valid = Tensor::cat(&[&Tensor::ones((b, nv), valid.dtype(), dev)?, valid], 1)?;
        let joint_bias = padding_bias(&joint_valid)?;
        let encoded = self.vl.forward(&joint, &joint_bias)?;
        let visual = encoded.narrow(1, 0, nv)?;
        let text_enc = encoded.narrow(1, nv, t)?;
        let text_bias_flat = valid.affine(1e9, -1e9)?;
        let query = if self.cfg.query_from_text_encoder {
            let both = Tensor::cat(&[&text_enc, &text], 1)?;
            self.query_encoder.forward(&both, &Tensor::cat(&[&text_bias_flat, &text_bias_flat], 1)?)?
        } else {
            self.query_encoder.forward(&text_enc, &text_bias_flat)?
        };
        let query = self.query_decoder.forward(&query, &encoded, &joint_bias)?;
        let visual_class_logits = self.visual_classes.forward(&visual)?;
        let query_class_logits = self.query_classes.forward(&query)?.squeeze(1)?;
        let mut coarse_logits = self.coarse.forward(&query, &visual)?;
        if self.cfg.class_match {
            // log sum_c P(token is c) P(query means c), over the object classes (class 0, no
            // object, is left out: a background token matches nothing).
            let c = self.cfg.aux_classes;
            let pv = candle_nn::ops::softmax(&visual_class_logits, D::Minus1)?.narrow(2, 1, c - 1)?;
            let pq = candle_nn::ops::softmax(&query_class_logits, D::Minus1)?.narrow(1, 1, c - 1)?;
            let matched = pv.matmul(&pq.unsqueeze(2)?.contiguous()?)?.squeeze(2)?;
            coarse_logits = (coarse_logits + (matched + 1e-4)?.log()?)?;
        }
        let boxes = self.box_head.forward(&query, &coarse_logits)?;
        let mask_logits = self.mask_head.forward(images, &features.stem, &visual, &query, &coarse_logits)?;
        let token_class_logits = self.token_classes.forward(&features.stem)?;
        Ok(GroundingOutput {
            boxes,
            mask_logits,
            coarse_logits,
            token_class_logits,
            visual_class_logits,
            query_class_logits,
        })
    }
}
