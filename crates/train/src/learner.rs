//! The material classifier as burn-train's `Learner` sees it: a `TrainStep` whose loss is the
//! CAFN's deep-supervision objective and an `InferenceStep` that scores the final logits.
//!
//! Loss (paper §III-B, "intermediate supervision" / "complementarity-aware supervisions"):
//! `L = CE(ŷ, y) + λ Σ_l CE(ŷ_l, y)` over the auxiliary logits `ŷ_l` of the fusion levels. The
//! paper does not give λ; it is `aux_weight` in the training config. The baselines have no
//! auxiliary logits, so for them `L = CE(ŷ, y)`.

use burn::module::Module;
use burn::nn::loss::CrossEntropyLossConfig;
use burn::tensor::{Int, Tensor};
use burn::train::{ClassificationOutput, InferenceStep, TrainOutput, TrainStep};
use matmap_data::crops::CropBatch;
use matmap_model::{MaterialModel, MaterialOutput};

/// The model plus the loss weighting; the weighting is a constant, not a parameter.
#[derive(Module, Debug)]
pub struct MaterialLearner {
    pub model: MaterialModel,
    pub aux_weight: f64,
    /// Per-class weights of every cross-entropy term (`class_balance`); unweighted when `None`.
    /// Not part of the record: a resumed run recomputes them from the same training split.
    #[module(skip)]
    pub class_weights: Option<Vec<f32>>,
}

impl MaterialLearner {
    pub fn new(model: MaterialModel, aux_weight: f64) -> Self {
        MaterialLearner { model, aux_weight, class_weights: None }
    }

    pub fn with_class_weights(mut self, weights: Option<Vec<f32>>) -> Self {
        self.class_weights = weights;
        self
    }

    /// Forward on one batch and the deep-supervision loss.
    pub fn forward_classification(&self, batch: CropBatch) -> ClassificationOutput {
        let MaterialOutput { logits, aux_logits } = self.model.forward(batch.rgb, batch.depth);
        let loss = deep_supervision_loss(
            &logits,
            &aux_logits,
            &batch.targets,
            self.aux_weight,
            self.class_weights.as_deref(),
        );
        ClassificationOutput::new(loss, logits, batch.targets)
    }
}

/// `CE(logits) + aux_weight · Σ CE(aux)`, each cross-entropy a batch mean; with `class_weights`
/// a weighted mean, `Σ w_y · CE / Σ w_y` (PyTorch's `CrossEntropyLoss(weight=…)`).
pub fn deep_supervision_loss(
    logits: &Tensor<2>,
    aux_logits: &[Tensor<2>],
    targets: &Tensor<1, Int>,
    aux_weight: f64,
    class_weights: Option<&[f32]>,
) -> Tensor<1> {
    let ce =
        CrossEntropyLossConfig::new().with_weights(class_weights.map(<[f32]>::to_vec)).init(&logits.device());
    let mut loss = ce.forward(logits.clone(), targets.clone());
    if aux_weight > 0.0 {
        for aux in aux_logits {
            loss = loss + ce.forward(aux.clone(), targets.clone()).mul_scalar(aux_weight);
        }
    }
    loss
}

impl TrainStep for MaterialLearner {
    type Input = CropBatch;
    type Output = ClassificationOutput;

    fn step(&self, batch: CropBatch) -> TrainOutput<ClassificationOutput> {
        let item = self.forward_classification(batch);
        TrainOutput::new(self, item.loss.backward(), item)
    }
}

impl InferenceStep for MaterialLearner {
    type Input = CropBatch;
    type Output = ClassificationOutput;

    fn step(&self, batch: CropBatch) -> ClassificationOutput {
        self.forward_classification(batch)
    }
}
