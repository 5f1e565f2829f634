//! Reader for detection datasets in the YOLO text layout: `images/[<split>/]*.{png,jpg,jpeg}`,
//! `labels/[<split>/]<stem>.txt` with one `class cx cy w h` line per box (normalised to the
//! image), the split folder being optional (`train`, `val`, as the synthetic world writes), and the
//! class names in `classes.txt` (one per line) or `data.toml` (`names = [...]`). An image without
//! a label file has no objects (YOLOv5's convention for background images). Labels are parsed and
//! checked when the dataset is opened; images are decoded when an item is read.

use std::path::{Path, PathBuf};

use super::batch::{DetectionItem, LabelBox};
use super::error::YoloError;

/// A YOLO-layout detection dataset.
#[derive(Debug, Clone)]
pub struct YoloDataset {
    root: PathBuf,
    classes: Vec<String>,
    entries: Vec<(PathBuf, Vec<LabelBox>)>,
}

/// Parses one label file's text; errors name `path` and the line.
pub fn parse_labels(text: &str, path: &Path, num_classes: usize) -> Result<Vec<LabelBox>, YoloError> {
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        let at = |m: String| YoloError::parse(path, format!("line {}: {m}", n + 1));
        let fields: Vec<&str> = line.split_whitespace().collect();
        if fields.len() != 5 {
            return Err(at(format!("expected `class cx cy w h`, found {} fields", fields.len())));
        }
        let class: usize = fields[0]
            .parse()
            .map_err(|_| at(format!("class `{}` is not a non-negative integer", fields[0])))?;
        if class >= num_classes {
            return Err(at(format!(
                "class {class} is out of range: the dataset names {num_classes} classes"
            )));
        }
        let mut v = [0.0f32; 4];
        for (slot, field) in v.iter_mut().zip(&fields[1..]) {
            *slot = field.parse().map_err(|_| at(format!("`{field}` is not a number")))?;
        }
        let [cx, cy, w, h] = v;
        if !v.iter().all(|x| x.is_finite() && (0.0..=1.0).contains(x)) || w <= 0.0 || h <= 0.0 {
            return Err(at(format!(
                "box {cx} {cy} {w} {h} is not normalised to (0, 1] (width and height > 0)"
            )));
        }
        out.push(LabelBox { class, cx, cy, w, h });
    }
    Ok(out)
}

fn read_classes(root: &Path) -> Result<Vec<String>, YoloError> {
    let txt = root.join("classes.txt");
    let toml_path = root.join("data.toml");
    let classes: Vec<String> = if txt.is_file() {
        std::fs::read_to_string(&txt)
            .map_err(|e| YoloError::io(&txt, e))?
            .lines()
            .map(str::trim)
            .filter(|l| !l.is_empty())
            .map(String::from)
            .collect()
    } else if toml_path.is_file() {
        #[derive(serde::Deserialize)]
        struct Data {
            names: Vec<String>,
        }
        let text = std::fs::read_to_string(&toml_path).map_err(|e| YoloError::io(&toml_path, e))?;
        toml::from_str::<Data>(&text).map_err(|e| YoloError::parse(&toml_path, e.to_string()))?.names
    } else {
        return Err(YoloError::Layout {
            path: root.into(),
            message: "no classes.txt or data.toml naming the classes".into(),
        });
    };
    if classes.is_empty() {
        return Err(YoloError::Layout { path: root.into(), message: "the class list is empty".into() });
    }
    Ok(classes)
}

impl YoloDataset {
    /// Opens `root` with images directly in `images/`, reading the class list and every label
    /// file.
    pub fn open(root: impl AsRef<Path>) -> Result<Self, YoloError> {
        Self::open_folder(root.as_ref(), None)
    }

    /// Opens split `split` of `root`: `images/<split>/` and `labels/<split>/`.
    pub fn open_split(root: impl AsRef<Path>, split: &str) -> Result<Self, YoloError> {
        Self::open_folder(root.as_ref(), Some(split))
    }

    fn open_folder(root: &Path, split: Option<&str>) -> Result<Self, YoloError> {
        let root = root.to_path_buf();
        let classes = read_classes(&root)?;
        let sub = |base: &str| match split {
            Some(s) => root.join(base).join(s),
            None => root.join(base),
        };
        let images = sub("images");
        let label_dir = sub("labels");
        let listing = std::fs::read_dir(&images).map_err(|e| YoloError::io(&images, e))?;
        let mut paths = Vec::new();
        for entry in listing {
            let path = entry.map_err(|e| YoloError::io(&images, e))?.path();
            let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
            if matches!(ext.as_deref(), Some("png" | "jpg" | "jpeg")) {
                paths.push(path);
            }
        }
        paths.sort();
        if paths.is_empty() {
            return Err(YoloError::Layout { path: images, message: "no .png/.jpg images".into() });
        }
        let mut entries = Vec::with_capacity(paths.len());
        for path in paths {
            let stem = path.file_stem().unwrap_or_default();
            let label = label_dir.join(format!("{}.txt", stem.to_string_lossy()));
            let labels = if label.is_file() {
                let text = std::fs::read_to_string(&label).map_err(|e| YoloError::io(&label, e))?;
                parse_labels(&text, &label, classes.len())?
            } else {
                Vec::new()
            };
            entries.push((path, labels));
        }
        Ok(Self { root, classes, entries })
    }

    /// The dataset folder.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// Class names in index order.
    pub fn classes(&self) -> &[String] {
        &self.classes
    }

    /// Number of images.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether there are no images (never true for an opened dataset).
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Image path and labels of item `index`.
    pub fn labels(&self, index: usize) -> Option<(&Path, &[LabelBox])> {
        self.entries.get(index).map(|(p, l)| (p.as_path(), l.as_slice()))
    }

    /// Boxes per class over the whole dataset.
    pub fn class_counts(&self) -> Vec<usize> {
        let mut counts = vec![0; self.classes.len()];
        for (_, labels) in &self.entries {
            for l in labels {
                counts[l.class] += 1;
            }
        }
        counts
    }

    /// Decodes item `index`: the RGB image and its labels.
    pub fn item(&self, index: usize) -> Result<DetectionItem, YoloError> {
        let (path, labels) = self.entries.get(index).ok_or_else(|| YoloError::Layout {
            path: self.root.clone(),
            message: format!("item {index} out of range ({} images)", self.entries.len()),
        })?;
        let image = image::open(path)
            .map_err(|e| YoloError::Image { path: path.clone(), message: e.to_string() })?
            .to_rgb8();
        Ok(DetectionItem { image, labels: labels.clone() })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(path: &Path, text: &str) {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(path, text).unwrap();
    }

    #[test]
    fn reads_layout_with_classes_txt_and_background_images() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path();
        write(&root.join("classes.txt"), "chair\ndoor\n\n");
        std::fs::create_dir_all(root.join("images")).unwrap();
        image::RgbImage::from_pixel(8, 6, image::Rgb([1, 2, 3])).save(root.join("images/a.png")).unwrap();
        image::RgbImage::new(4, 4).save(root.join("images/b.png")).unwrap();
        write(&root.join("labels/a.txt"), "1 0.5 0.5 0.25 0.5\n0 0.1 0.2 0.1 0.1\n");
        let ds = YoloDataset::open(root).unwrap();
        assert_eq!(ds.classes(), ["chair", "door"]);
        assert_eq!(ds.len(), 2);
        assert_eq!(ds.class_counts(), vec![1, 1]);
        let item = ds.item(0).unwrap();
        assert_eq!(item.image.dimensions(), (8, 6));
        assert_eq!(item.labels[0].class, 1);
        assert!(ds.item(1).unwrap().labels.is_empty());
    }

    #[test]
    fn split_folders_are_read() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path();
        write(&root.join("classes.txt"), "desk\nchair\n");
        std::fs::create_dir_all(root.join("images/val")).unwrap();
        image::RgbImage::new(4, 4).save(root.join("images/val/f.png")).unwrap();
        write(&root.join("labels/val/f.txt"), "1 0.5 0.5 0.5 0.5\n");
        let ds = YoloDataset::open_split(root, "val").unwrap();
        assert_eq!(ds.class_counts(), vec![0, 1]);
        assert!(YoloDataset::open_split(root, "train").is_err());
    }

    #[test]
    fn data_toml_names_the_classes() {
        let dir = tempfile::tempdir().unwrap();
        write(&dir.path().join("data.toml"), "names = [\"mat\", \"robot\", \"trash bin\"]\n");
        std::fs::create_dir_all(dir.path().join("images")).unwrap();
        image::RgbImage::new(4, 4).save(dir.path().join("images/x.jpg")).unwrap();
        let ds = YoloDataset::open(dir.path()).unwrap();
        assert_eq!(ds.classes()[2], "trash bin");
    }

    #[test]
    fn bad_labels_name_file_and_line() {
        let p = Path::new("labels/a.txt");
        let err = parse_labels("0 0.5 0.5 0.1 0.1\n7 0.5 0.5 0.1 0.1\n", p, 2).unwrap_err().to_string();
        assert!(err.contains("labels/a.txt") && err.contains("line 2") && err.contains("class 7"), "{err}");
        let err = parse_labels("0 0.5 0.5 1.5 0.1", p, 2).unwrap_err().to_string();
        assert!(err.contains("line 1") && err.contains("normalised"), "{err}");
        let err = parse_labels("0 0.5 0.5 0.1", p, 2).unwrap_err().to_string();
        assert!(err.contains("4 fields"), "{err}");
    }

    #[test]
    fn missing_pieces_are_layout_errors() {
        let dir = tempfile::tempdir().unwrap();
        let err = YoloDataset::open(dir.path()).unwrap_err().to_string();
        assert!(err.contains("classes.txt"), "{err}");
        write(&dir.path().join("classes.txt"), "a\n");
        let err = YoloDataset::open(dir.path()).unwrap_err().to_string();
        assert!(err.contains("images"), "{err}");
        std::fs::create_dir_all(dir.path().join("images")).unwrap();
        write(&dir.path().join("images/broken.png"), "not a png");
        let ds = YoloDataset::open(dir.path()).unwrap();
        let err = ds.item(0).unwrap_err().to_string();
        assert!(err.contains("broken.png") && err.contains("cannot decode"), "{err}");
    }
}
