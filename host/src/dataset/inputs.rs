//! `pitchvision dataset inputs`: the letterboxed frame, its labels in the
//! network's coordinates and the S plane, what `train/` reads.

use super::*;

/// `NAME.png` → `NAME.net.png` (the letterboxed frame) and `NAME.net.txt`
/// (its labels).
pub fn input_paths(image: &Path) -> (PathBuf, PathBuf) {
    (
        image.with_extension("net.png"),
        image.with_extension("net.txt"),
    )
}

/// `NAME.png` → `NAME.net.ignore.txt`, the ignored regions in the network's
/// coordinates.
pub fn regions_path(image: &Path) -> PathBuf {
    image.with_extension("net.ignore.txt")
}

/// The label lines `found`, moved into the letterboxed input, one a line.
fn letterboxed_lines(
    found: &[(String, String)],
    letterbox: &Letterbox,
    camera: (u32, u32),
    check: impl Fn(&str) -> Option<String>,
) -> anyhow::Result<String> {
    let mut text = String::new();
    for (at, line) in found {
        if let Some(problem) = check(line) {
            anyhow::bail!("{at}: {problem} (`pitchvision dataset check` lists every problem)");
        }
        let moved = letterboxed_label(line, letterbox, camera)
            .with_context(|| format!("{at}: not a label line"))?;
        text.push_str(&moved);
        text.push('\n');
    }
    Ok(text)
}

/// The frame letterboxed into the network input as the detector does it
/// ([`letterbox_rgb`]), as 8-bit RGB: the core's resampling yields whole
/// values before its final division by 255, so they come back exactly.
pub fn letterboxed_rgb(frame: &RgbImage, letterbox: &Letterbox) -> anyhow::Result<Vec<u8>> {
    let (width, height) = (letterbox.width as usize, letterbox.height as usize);
    let mut planes = vec![0.0f32; 3 * width * height];
    let scratch = LetterboxScratch {
        columns: &mut vec![0; width],
        column_weights: &mut vec![0; width],
        rows: &mut vec![0; height],
        row_weights: &mut vec![0; height],
        blended: &mut vec![0; 3 * frame.width() as usize],
    };
    letterbox_rgb(
        &frame.view(),
        ChannelOrder::Rgb,
        letterbox,
        scratch,
        &mut planes,
    )?;
    let plane = width * height;
    Ok((0..plane)
        .flat_map(|i| [0, 1, 2].map(|c| (planes[c * plane + i] * 255.0).round() as u8))
        .collect())
}

/// One YOLO label line of a `camera_width × camera_height` frame, in the
/// letterboxed input's normalised coordinates (box edges map as pixel
/// edges: `net = camera · scale + pad`); `None` for a line that is not five
/// numbers.
pub fn letterboxed_label(line: &str, letterbox: &Letterbox, camera: (u32, u32)) -> Option<String> {
    let fields: Vec<f64> = line
        .split_whitespace()
        .map(|f| f.parse::<f64>().ok())
        .collect::<Option<_>>()?;
    let [class, cx, cy, w, h] = fields[..] else {
        return None;
    };
    let (camera_w, camera_h) = (camera.0 as f64, camera.1 as f64);
    let corners = [cx - w / 2.0, cy - h / 2.0, cx + w / 2.0, cy + h / 2.0];
    let [x0, y0, x1, y1] = letterbox.box_to_network([
        (corners[0] * camera_w) as f32,
        (corners[1] * camera_h) as f32,
        (corners[2] * camera_w) as f32,
        (corners[3] * camera_h) as f32,
    ]);
    let (net_w, net_h) = (letterbox.width as f32, letterbox.height as f32);
    Some(format!(
        "{} {:.6} {:.6} {:.6} {:.6}",
        class as u32,
        (x0 + x1) / 2.0 / net_w,
        (y0 + y1) / 2.0 / net_h,
        (x1 - x0) / net_w,
        (y1 - y0) / net_h
    ))
}

pub(super) fn inputs_command(args: &InputsArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let mut builder = SChannelBuilder::default();
    let source = LabelSource::new(args.coco.as_deref())?;
    let (mut frames, mut with_s, mut ignored, mut regions) = (0, 0, 0, 0);
    for entry in entries(&args.dir)? {
        let name = entry.image.display().to_string();
        let frame = load_rgb(&entry.image)?;
        let camera_size = (frame.width(), frame.height());
        let camera = load_camera(&entry.sidecar)
            .with_context(|| format!("{name}: camera ({})", entry.sidecar.display()))?;
        let i = camera.intrinsics();
        anyhow::ensure!(
            (i.width, i.height) == camera_size,
            "{name}: the image is {}×{}, its camera {}×{}",
            camera_size.0,
            camera_size.1,
            i.width,
            i.height
        );
        let letterbox = Letterbox::new(camera_size.0, camera_size.1, args.size.0, args.size.1)?;
        let found = source
            .frame(
                &args.dir,
                &entry.image,
                &entry.labels,
                camera_size,
                &args.classes,
                &args.ignore,
            )
            .map_err(|problem| anyhow::anyhow!("{name}: {problem}"))?;
        ignored += found.ignored;
        regions += found.regions.len();
        let labels = letterboxed_lines(&found.lines, &letterbox, camera_size, |line| {
            check_label(line, &args.classes)
        })?;
        let region_lines = letterboxed_lines(&found.regions, &letterbox, camera_size, |line| {
            check_label(line, &args.ignore)
        })?;
        let (image_path, labels_path) = input_paths(&entry.image);
        let region_path = regions_path(&entry.image);
        if args.ignore.is_empty() {
            // No regions of an earlier run stay beside labels of this one.
            if region_path.exists() {
                std::fs::remove_file(&region_path)
                    .with_context(|| format!("cannot remove {}", region_path.display()))?;
            }
        } else {
            std::fs::write(&region_path, region_lines)
                .with_context(|| format!("cannot write {}", region_path.display()))?;
        }
        save_rgb(
            &image_path,
            args.size.0,
            args.size.1,
            letterboxed_rgb(&frame, &letterbox)?,
        )?;
        std::fs::write(&labels_path, labels)
            .with_context(|| format!("cannot write {}", labels_path.display()))?;
        frames += 1;
        // Without a pose the frame has no S: it trains RGB models only.
        if let Ok(pose) = load_pose(&entry.sidecar) {
            let plane = s_plane(&mut builder, camera, pose, args.size)
                .with_context(|| format!("{name}: S plane"))?;
            let path = s_plane_path(&entry.image);
            crate::npy::write_f32(&path, args.size.0 as usize, args.size.1 as usize, &plane)?;
            with_s += 1;
        }
    }
    anyhow::ensure!(frames > 0, "{}: no frames", args.dir.display());
    writeln!(
        out,
        "{}: {frames} frames at {}×{} (NAME.net.png, NAME.net.txt), {with_s} with an S plane (NAME.s.npy), {} without a pose (RGB only), {regions} boxes of ignored regions (NAME.net.ignore.txt), {ignored} COCO boxes of other categories left out",
        args.dir.display(),
        args.size.0,
        args.size.1,
        frames - with_s
    )?;
    Ok(())
}
