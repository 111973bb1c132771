//! COCO files, the parts pitchvision reads and writes: a ground-truth file
//! (`coco_SPLIT.json`, as `pitchvision synth` writes it or a team labels
//! it) and detections in COCO results format (`pitchvision eval --json`,
//! the format pycocotools scores).

use std::path::Path;

use anyhow::Context;
use serde::{Deserialize, Serialize};

/// A COCO ground-truth file (the parts used here).
#[derive(Debug, Deserialize)]
pub struct CocoDataset {
    /// Images.
    pub images: Vec<CocoImage>,
    /// Boxes.
    pub annotations: Vec<CocoAnnotation>,
    /// Classes.
    pub categories: Vec<CocoCategory>,
}

/// A COCO image.
#[derive(Debug, Deserialize)]
pub struct CocoImage {
    /// Id.
    pub id: u64,
    /// Path relative to the dataset directory.
    pub file_name: String,
    /// Width, pixels, where the file says.
    #[serde(default)]
    pub width: Option<u32>,
    /// Height, pixels, where the file says.
    #[serde(default)]
    pub height: Option<u32>,
}

/// A COCO box.
#[derive(Debug, Deserialize)]
pub struct CocoAnnotation {
    /// Annotation id, where the file gives one.
    #[serde(default)]
    pub id: Option<u64>,
    /// Image id.
    pub image_id: u64,
    /// Category id.
    pub category_id: u64,
    /// `[x, y, width, height]`, pixels.
    pub bbox: [f64; 4],
}

/// A COCO category.
#[derive(Debug, Deserialize)]
pub struct CocoCategory {
    /// Id.
    pub id: u64,
    /// Name.
    pub name: String,
}

/// One detection in COCO results format.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct CocoResult {
    /// Image id.
    pub image_id: u64,
    /// Category id.
    pub category_id: u64,
    /// `[x, y, width, height]`, pixels.
    pub bbox: [f64; 4],
    /// Score.
    pub score: f64,
}

/// Reads `file`, or `DIR/coco_SPLIT.json` without one.
pub fn load_ground_truth(
    dataset: &Path,
    split: &str,
    file: Option<&Path>,
) -> anyhow::Result<CocoDataset> {
    let path = file.map_or_else(
        || dataset.join(format!("coco_{split}.json")),
        Path::to_owned,
    );
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    serde_json::from_str(&text)
        .with_context(|| format!("{}: not a COCO ground-truth file", path.display()))
}
