//! Where a dataset's labels come from: YOLO files beside the frames
//! (`NAME.txt`: `class cx cy w h`, normalised), or one COCO file for the
//! whole folder (an ImageTagger or TORSO-21 export: `images`, `annotations`
//! with `bbox = [x, y, w, h]` in pixels, `categories`). Either way a frame's
//! labels come out as YOLO lines in the model's class order, so checking and
//! letterboxing read one form. COCO categories outside the model's list
//! (TORSO-21's line intersections, say) are left out and counted, except
//! the categories named as ignored regions (people beside the field, whole
//! goals): their boxes come out apart, neither objects nor background for
//! training. An image the COCO file does not list has no labels.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use anyhow::Context;

use crate::coco::load_ground_truth;

/// A frame's labels as YOLO lines.
#[derive(Debug, Default, PartialEq)]
pub struct FrameLabels {
    /// `(where, line)`: the file and line (YOLO) or the file and annotation
    /// id (COCO) for messages, and the label line.
    pub lines: Vec<(String, String)>,
    /// COCO boxes of categories outside the model's list, left out.
    pub ignored: usize,
    /// `(where, line)` of the boxes of the ignored-region categories, as
    /// YOLO lines whose class is the category's place in that list.
    pub regions: Vec<(String, String)>,
}

/// The label source of a dataset.
#[derive(Debug)]
pub enum LabelSource {
    /// `NAME.txt` beside each frame (or under `labels/` in the `synth`
    /// layout).
    Yolo,
    /// One COCO file.
    Coco(CocoLabels),
}

impl LabelSource {
    /// YOLO files, or the COCO file at `coco`.
    pub fn new(coco: Option<&Path>) -> anyhow::Result<Self> {
        Ok(match coco {
            Some(path) => Self::Coco(CocoLabels::load(path)?),
            None => Self::Yolo,
        })
    }

    /// The labels of the frame `image` (of `width × height`) of the dataset
    /// in `dir`, whose YOLO file would be `yolo`, with the COCO categories
    /// `regions` as ignored regions; `Err` with a message when it has none.
    pub fn frame(
        &self,
        dir: &Path,
        image: &Path,
        yolo: &Path,
        (width, height): (u32, u32),
        classes: &[String],
        regions: &[String],
    ) -> Result<FrameLabels, String> {
        match self {
            Self::Yolo => {
                let text = std::fs::read_to_string(yolo)
                    .map_err(|_| format!("no labels ({})", yolo.display()))?;
                let lines = text
                    .lines()
                    .enumerate()
                    .filter(|(_, line)| !line.trim().is_empty())
                    .map(|(number, line)| {
                        (
                            format!("{}:{}", yolo.display(), number + 1),
                            line.to_owned(),
                        )
                    })
                    .collect();
                Ok(FrameLabels {
                    lines,
                    ..FrameLabels::default()
                })
            }
            Self::Coco(coco) => coco.frame(dir, image, (width, height), classes, regions),
        }
    }
}

/// One image's boxes of a COCO file.
#[derive(Debug, Default)]
struct CocoFrame {
    size: Option<(u32, u32)>,
    /// `(annotation id, category name, [x, y, w, h] px)`.
    boxes: Vec<(u64, String, [f64; 4])>,
}

/// A COCO file's boxes by image.
#[derive(Debug)]
pub struct CocoLabels {
    file: PathBuf,
    frames: Vec<CocoFrame>,
    /// `file_name` as written → frame.
    by_path: HashMap<String, usize>,
    /// The file name alone → frame, when only one image has it.
    by_name: HashMap<String, Option<usize>>,
}

impl CocoLabels {
    /// Reads a COCO file.
    pub fn load(path: &Path) -> anyhow::Result<Self> {
        let file = load_ground_truth(Path::new(""), "", Some(path))?;
        let categories: HashMap<u64, String> = file
            .categories
            .into_iter()
            .map(|c| (c.id, c.name))
            .collect();
        let mut frames = Vec::new();
        let (mut by_path, mut by_name, mut by_id) =
            (HashMap::new(), HashMap::new(), HashMap::new());
        for image in file.images {
            let index = frames.len();
            frames.push(CocoFrame {
                size: image.width.zip(image.height),
                boxes: Vec::new(),
            });
            by_id.insert(image.id, index);
            let name = Path::new(&image.file_name)
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            by_name
                .entry(name)
                .and_modify(|other| *other = None)
                .or_insert(Some(index));
            by_path.insert(image.file_name, index);
        }
        for (k, annotation) in file.annotations.into_iter().enumerate() {
            let id = annotation.id.unwrap_or(k as u64);
            let frame = by_id.get(&annotation.image_id).with_context(|| {
                format!(
                    "{}: annotation {id} names image {}, which it does not list",
                    path.display(),
                    annotation.image_id
                )
            })?;
            let category = categories.get(&annotation.category_id).with_context(|| {
                format!(
                    "{}: annotation {id} names category {}, which it does not list",
                    path.display(),
                    annotation.category_id
                )
            })?;
            frames[*frame]
                .boxes
                .push((id, category.clone(), annotation.bbox));
        }
        Ok(Self {
            file: path.to_owned(),
            frames,
            by_path,
            by_name,
        })
    }

    fn frame(
        &self,
        dir: &Path,
        image: &Path,
        (width, height): (u32, u32),
        classes: &[String],
        regions: &[String],
    ) -> Result<FrameLabels, String> {
        let relative = image
            .strip_prefix(dir)
            .map(|p| p.to_string_lossy().into_owned())
            .unwrap_or_default();
        let name = image
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let index = self
            .by_path
            .get(&relative)
            .copied()
            .or_else(|| self.by_name.get(&name).copied().flatten())
            .ok_or_else(|| format!("no labels (not in {})", self.file.display()))?;
        let frame = &self.frames[index];
        if let Some((w, h)) = frame.size.filter(|&size| size != (width, height)) {
            return Err(format!(
                "the image is {width}×{height}, {} says {w}×{h}",
                self.file.display()
            ));
        }
        let mut labels = FrameLabels::default();
        let named = |list: &[String], category: &str| {
            list.iter().position(|c| c.eq_ignore_ascii_case(category))
        };
        for (id, category, [x, y, w, h]) in &frame.boxes {
            let (into, class) = match (named(classes, category), named(regions, category)) {
                (Some(class), _) => (&mut labels.lines, class),
                (None, Some(region)) => (&mut labels.regions, region),
                (None, None) => {
                    labels.ignored += 1;
                    continue;
                }
            };
            let (fw, fh) = (width as f64, height as f64);
            let line = format!(
                "{class} {:.6} {:.6} {:.6} {:.6}",
                (x + w / 2.0) / fw,
                (y + h / 2.0) / fh,
                w / fw,
                h / fh
            );
            into.push((format!("{} annotation {id}", self.file.display()), line));
        }
        Ok(labels)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn classes() -> Vec<String> {
        ["ball", "goalpost", "robot"].map(String::from).to_vec()
    }

    #[test]
    fn coco_boxes_become_yolo_lines_in_the_models_order() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("export.json");
        let coco = serde_json::json!({
            "images": [
                {"id": 7, "file_name": "a/frame.png", "width": 200, "height": 100},
                {"id": 8, "file_name": "other.png"}
            ],
            "annotations": [
                {"id": 1, "image_id": 7, "category_id": 3, "bbox": [10.0, 20.0, 40.0, 30.0]},
                {"id": 2, "image_id": 7, "category_id": 9, "bbox": [0.0, 0.0, 5.0, 5.0]},
                {"id": 3, "image_id": 7, "category_id": 1, "bbox": [100.0, 50.0, 10.0, 10.0]}
            ],
            "categories": [
                {"id": 1, "name": "Ball"}, {"id": 3, "name": "robot"}, {"id": 9, "name": "L-Intersection"}
            ]
        });
        std::fs::write(&file, coco.to_string()).unwrap();
        let source = LabelSource::new(Some(&file)).unwrap();
        let image = dir.path().join("a/frame.png");
        let found = source
            .frame(
                dir.path(),
                &image,
                Path::new("unused.txt"),
                (200, 100),
                &classes(),
                &[],
            )
            .unwrap();
        let lines: Vec<&str> = found.lines.iter().map(|(_, l)| l.as_str()).collect();
        // Robot: centre (30, 35) of 200×100, size 40×30; ball: centre (105, 55).
        assert_eq!(
            lines,
            [
                "2 0.150000 0.350000 0.200000 0.300000",
                "0 0.525000 0.550000 0.050000 0.100000"
            ]
        );
        assert_eq!(found.ignored, 1);
        assert!(found.lines[0].0.ends_with("export.json annotation 1"));
        // Found by its file name alone, too; another size is refused; an
        // image the file does not list has no labels.
        let moved = dir.path().join("elsewhere/frame.png");
        assert!(source
            .frame(
                dir.path(),
                &moved,
                Path::new("x"),
                (200, 100),
                &classes(),
                &[]
            )
            .is_ok());
        let error = source
            .frame(
                dir.path(),
                &image,
                Path::new("x"),
                (640, 480),
                &classes(),
                &[],
            )
            .unwrap_err();
        assert!(error.contains("says 200×100"), "{error}");
        let error = source
            .frame(
                dir.path(),
                Path::new("/x/missing.png"),
                Path::new("x"),
                (1, 1),
                &classes(),
                &[],
            )
            .unwrap_err();
        assert!(error.contains("not in"), "{error}");
        // A category named as an ignored region comes out apart, its class
        // its place in that list.
        let regions = ["human", "l-intersection"].map(String::from);
        let found = source
            .frame(
                dir.path(),
                &image,
                Path::new("x"),
                (200, 100),
                &classes(),
                &regions,
            )
            .unwrap();
        assert_eq!(found.lines.len(), 2);
        assert_eq!(found.ignored, 0);
        let regions: Vec<&str> = found.regions.iter().map(|(_, l)| l.as_str()).collect();
        assert_eq!(regions, ["1 0.012500 0.025000 0.025000 0.050000"]);
    }

    #[test]
    fn a_broken_coco_file_is_an_error_naming_it() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("export.json");
        std::fs::write(
            &file,
            r#"{"images": [], "annotations": [{"image_id": 1, "category_id": 1, "bbox": [0, 0, 1, 1]}], "categories": []}"#,
        )
        .unwrap();
        let error = format!("{:#}", LabelSource::new(Some(&file)).unwrap_err());
        assert!(error.contains("names image 1"), "{error}");
        std::fs::write(&file, "{}").unwrap();
        let error = format!("{:#}", LabelSource::new(Some(&file)).unwrap_err());
        assert!(error.contains("not a COCO ground-truth file"), "{error}");
    }
}
