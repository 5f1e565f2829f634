//! Anchor boxes of the three detection scales (YOLOv5: three anchors per scale at strides
//! 8/16/32). Kept as plain data beside the module so that decoding and the loss share one copy.

/// Anchors in input pixels per scale, and the scale strides.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnchorSet {
    anchors: [[[f32; 2]; 3]; 3],
    strides: [f32; 3],
}

impl AnchorSet {
    /// `anchors[level][a] = [w, h]` in pixels; `strides[level]` in pixels per grid cell.
    pub fn new(anchors: [[[f32; 2]; 3]; 3], strides: [f32; 3]) -> Self {
        Self { anchors, strides }
    }

    /// Number of scales (3).
    pub fn levels(&self) -> usize {
        self.anchors.len()
    }

    /// Anchors per scale (3).
    pub fn per_level(&self) -> usize {
        self.anchors[0].len()
    }

    /// Stride of scale `level` in pixels.
    pub fn stride(&self, level: usize) -> f32 {
        self.strides[level]
    }

    /// Anchor `a` of scale `level` as `[w, h]` in input pixels (YOLOv5 `anchor_grid`).
    pub fn pixels(&self, level: usize, a: usize) -> [f32; 2] {
        self.anchors[level][a]
    }

    /// Anchor `a` of scale `level` as `[w, h]` in grid cells of that scale (YOLOv5 `anchors`
    /// after division by the stride, used for target matching and the loss).
    pub fn grid_units(&self, level: usize, a: usize) -> [f32; 2] {
        let [w, h] = self.anchors[level][a];
        [w / self.strides[level], h / self.strides[level]]
    }
}
