//! matmap-train: training loops, cross-validation, metrics, reports, TensorBoard logging and ONNX export.
