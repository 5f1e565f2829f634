//! `matmap vocab --sequence PATH... --out FILE`: trains the bag-of-words vocabulary that SLAM's
//! relocalisation and loop closing use (hierarchical k-majority on ORB descriptors).

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use matmap_slam::SlamConfig;
use matmap_slam::bow::{Vocabulary, VocabularyParams, training_descriptors};

use super::sequence::{self, SequenceArgs};

#[derive(Args, Debug)]
pub struct VocabArgs {
    /// Training sequences (TUM folders or ROS1 bags); repeat for several.
    #[arg(long = "sequence", required = true)]
    pub sequences: Vec<PathBuf>,
    /// Output vocabulary (binary, see crates/slam/src/bow/vocabulary.rs); the shipped one
    /// is configs/slam/vocab-synth.bin.
    #[arg(long)]
    pub out: PathBuf,
    /// SLAM settings whose [orb] section extracts the descriptors (default: configs/slam.toml).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Branching factor k of the vocabulary tree.
    #[arg(long, default_value_t = 8)]
    pub k: usize,
    /// Depth L of the tree (up to k^L words).
    #[arg(long, default_value_t = 4)]
    pub levels: usize,
    /// Use every N-th frame as a training image.
    #[arg(long, default_value_t = 1)]
    pub step: usize,
    /// k-majority iterations per node, at most.
    #[arg(long, default_value_t = 10)]
    pub iterations: usize,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

pub fn run(a: VocabArgs) -> anyhow::Result<()> {
    anyhow::ensure!(a.k >= 2 && a.levels >= 1, "--k must be at least 2 and --levels at least 1");
    let config = match &a.config {
        Some(p) => SlamConfig::load(p)?,
        None => SlamConfig::default(),
    };
    let extractor = config.orb.init();
    let mut images = Vec::new();
    for path in &a.sequences {
        let args = SequenceArgs {
            sequence: path.clone(),
            camera: None,
            groundtruth: None,
            groundtruth_topic: None,
            groundtruth_tf: None,
            rgb_topic: "/camera/rgb/image_color".into(),
            depth_topic: "/camera/depth/image".into(),
            camera_info_topic: "/camera/rgb/camera_info".into(),
            max_frames: None,
        };
        let mut opened = sequence::open(&args)?;
        let d = training_descriptors(opened.source.as_mut(), &extractor, a.step)
            .with_context(|| format!("reading {}", path.display()))?;
        eprintln!("{}: {} training images", path.display(), d.len());
        images.extend(d);
    }
    let n: usize = images.iter().map(Vec::len).sum();
    anyhow::ensure!(n > 0, "the sequences gave no ORB features to train on");
    let params = VocabularyParams { k: a.k, levels: a.levels, iterations: a.iterations, seed: a.seed };
    let t = std::time::Instant::now();
    let voc = Vocabulary::train(&images, &params);
    voc.save(&a.out)?;
    eprintln!(
        "vocabulary: {} words (k={}, L={}) from {n} descriptors of {} images in {:.1} s → {}",
        voc.n_words(),
        a.k,
        a.levels,
        images.len(),
        t.elapsed().as_secs_f64(),
        a.out.display()
    );
    Ok(())
}
