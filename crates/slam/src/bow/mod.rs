//! Place recognition with a bag of binary words (Gálvez-López & Tardós 2012): the vocabulary
//! tree and the keyframe database (inverted file) that loop closing and relocalisation query.

pub mod database;
pub mod matching;
pub mod vocabulary;

pub use database::KeyframeDatabase;
pub use vocabulary::{BowVector, FeatureVector, Vocabulary, VocabularyParams, score};

/// The shipped vocabulary (`configs/slam/vocab-synth.bin`, trained on the synthetic world by
/// `matmap vocab`), embedded so a fresh build needs no file at run time.
pub const SHIPPED_VOCABULARY: &[u8] = include_bytes!("../../../../configs/slam/vocab-synth.bin");

/// The shipped vocabulary, parsed once.
pub fn shipped() -> std::sync::Arc<Vocabulary> {
    static V: std::sync::OnceLock<std::sync::Arc<Vocabulary>> = std::sync::OnceLock::new();
    V.get_or_init(|| {
        std::sync::Arc::new(
            Vocabulary::from_bytes(SHIPPED_VOCABULARY)
                .expect("configs/slam/vocab-synth.bin is valid (checked by a test)"),
        )
    })
    .clone()
}

/// The ORB descriptors of every `step`-th frame of `source` (one `Vec` per frame), the training
/// images of [`Vocabulary::train`].
pub fn training_descriptors(
    source: &mut dyn matmap_data::frame::RgbdSource,
    extractor: &crate::orb::OrbExtractor,
    step: usize,
) -> Result<Vec<Vec<crate::orb::Descriptor>>, crate::SlamError> {
    let mut out = Vec::new();
    let mut i = 0usize;
    while let Some(frame) = source.next_frame() {
        let frame = frame?;
        if i.is_multiple_of(step.max(1)) {
            let gray = crate::orb::GrayImage::from_rgb(&frame.rgb, crate::orb::extractor::EDGE_THRESHOLD);
            out.push(extractor.extract(&gray).1);
        }
        i += 1;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    #[test]
    fn shipped_vocabulary_loads() {
        let v = super::shipped();
        assert_eq!((v.k, v.levels), (8, 4));
        assert!(v.n_words() > 1000, "{} words", v.n_words());
    }
}
