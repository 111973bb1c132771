//! `pitchvision dataset check`: missing labels or poses, bad boxes and
//! classes, camera sizes.

use super::*;

/// What `check` found.
#[derive(Debug, Default)]
pub struct CheckReport {
    /// Frames read.
    pub frames: usize,
    /// Boxes read.
    pub boxes: usize,
    /// Frames per camera size `(width, height)`.
    pub sizes: BTreeMap<(u32, u32), usize>,
    /// One line per problem, naming the file.
    pub problems: Vec<String>,
    /// Frames without a label file.
    pub missing_labels: usize,
    /// Frames without a usable pose.
    pub missing_pose: usize,
    /// COCO boxes of categories outside the model's list, left out.
    pub ignored_boxes: usize,
}

/// Checks every frame of `dir` and its labels from `labels` against the
/// class list.
pub fn check(dir: &Path, labels: &LabelSource, classes: &[String]) -> anyhow::Result<CheckReport> {
    let mut report = CheckReport::default();
    for entry in entries(dir)? {
        report.frames += 1;
        let name = entry.image.display().to_string();
        let (width, height) = match image::image_dimensions(&entry.image) {
            Ok(size) => size,
            Err(error) => {
                report
                    .problems
                    .push(format!("{name}: unreadable image: {error}"));
                continue;
            }
        };
        *report.sizes.entry((width, height)).or_default() += 1;
        match load_camera(&entry.sidecar) {
            Ok(camera) => {
                let i = camera.intrinsics();
                if (i.width, i.height) != (width, height) {
                    report.problems.push(format!(
                        "{name}: the image is {width}×{height}, its camera {}×{}",
                        i.width, i.height
                    ));
                }
            }
            Err(error) => report.problems.push(format!(
                "{name}: no camera ({}): {:#}",
                entry.sidecar.display(),
                anyhow::Error::from(error)
            )),
        }
        if let Err(error) = load_pose(&entry.sidecar) {
            report.missing_pose += 1;
            report.problems.push(format!(
                "{name}: no pose ({}): {:#}",
                entry.sidecar.display(),
                anyhow::Error::from(error)
            ));
        }
        let found = match labels.frame(
            dir,
            &entry.image,
            &entry.labels,
            (width, height),
            classes,
            &[],
        ) {
            Ok(found) => found,
            Err(problem) => {
                report.missing_labels += 1;
                report.problems.push(format!("{name}: {problem}"));
                continue;
            }
        };
        report.ignored_boxes += found.ignored;
        for (at, line) in &found.lines {
            report.boxes += 1;
            if let Some(problem) = check_label(line, classes) {
                report.problems.push(format!("{at}: {problem}"));
            }
        }
    }
    Ok(report)
}

/// What is wrong with one YOLO label line, if anything. A box may touch the
/// image edge; it may not reach past it by more than half a pixel of a
/// 4000-pixel image.
pub(super) fn check_label(line: &str, classes: &[String]) -> Option<String> {
    let fields: Vec<&str> = line.split_whitespace().collect();
    if fields.len() != 5 {
        return Some(format!(
            "{} fields, expected `class cx cy w h`",
            fields.len()
        ));
    }
    let Ok(class) = fields[0].parse::<usize>() else {
        return Some(format!("class {:?} is not a number", fields[0]));
    };
    let numbers: Result<Vec<f64>, _> = fields[1..].iter().map(|f| f.parse::<f64>()).collect();
    let Ok(numbers) = numbers else {
        return Some("a coordinate is not a number".into());
    };
    if class >= classes.len() {
        return Some(format!(
            "class {class} is not in the model's list ({} classes: {})",
            classes.len(),
            classes.join(", ")
        ));
    }
    let [cx, cy, w, h] = [numbers[0], numbers[1], numbers[2], numbers[3]];
    if !(w > 0.0 && h > 0.0) {
        return Some(format!("box of size {w} × {h}"));
    }
    let slack = 1.25e-4;
    let outside = cx - w / 2.0 < -slack
        || cy - h / 2.0 < -slack
        || cx + w / 2.0 > 1.0 + slack
        || cy + h / 2.0 > 1.0 + slack;
    if outside || ![cx, cy, w, h].iter().all(|v| v.is_finite()) {
        return Some(format!(
            "box ({cx}, {cy}, {w}, {h}) reaches outside the image ({} class)",
            classes[class]
        ));
    }
    None
}

pub(super) fn check_command(args: &CheckArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let labels = LabelSource::new(args.coco.as_deref())?;
    let report = check(&args.dir, &labels, &args.classes)?;
    writeln!(
        out,
        "{}: {} frames, {} boxes",
        args.dir.display(),
        report.frames,
        report.boxes
    )?;
    for ((width, height), count) in &report.sizes {
        writeln!(out, "  camera {width}×{height}: {count} frames")?;
    }
    writeln!(
        out,
        "  without labels: {}, without a pose: {} (RGB only)",
        report.missing_labels, report.missing_pose
    )?;
    if report.ignored_boxes > 0 {
        writeln!(
            out,
            "  {} COCO boxes of other categories left out",
            report.ignored_boxes
        )?;
    }
    for problem in &report.problems {
        writeln!(out, "  {problem}")?;
    }
    anyhow::ensure!(report.frames > 0, "{}: no frames", args.dir.display());
    anyhow::ensure!(
        report.problems.is_empty(),
        "{} problems in {}",
        report.problems.len(),
        args.dir.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn label_lines_are_checked() {
        let classes: Vec<String> = ["ball", "goalpost", "robot"].map(String::from).to_vec();
        assert_eq!(check_label("0 0.5 0.5 0.1 0.1", &classes), None);
        assert_eq!(check_label("2 0.05 0.95 0.1 0.1", &classes), None);
        assert!(check_label("3 0.5 0.5 0.1 0.1", &classes)
            .unwrap()
            .contains("class 3"));
        assert!(check_label("0 0.97 0.5 0.1 0.1", &classes)
            .unwrap()
            .contains("outside"));
        assert!(check_label("0 0.5 0.5 0.1", &classes)
            .unwrap()
            .contains("4 fields"));
        assert!(check_label("0 0.5 0.5 0 0.1", &classes)
            .unwrap()
            .contains("size"));
        assert!(check_label("x 0.5 0.5 0.1 0.1", &classes)
            .unwrap()
            .contains("not a number"));
    }
}
