//! `pitchvision dataset s-planes`: each frame's S plane through the
//! detector's own code path, from its pose or from perturbed copies of it.

use super::*;

/// The S plane of one frame at the network input size, letterboxed.
pub fn s_plane(
    builder: &mut SChannelBuilder,
    camera: CameraModel,
    pose: CameraPose,
    size: (u32, u32),
) -> anyhow::Result<Vec<f32>> {
    let i = camera.intrinsics();
    let letterbox = Letterbox::new(i.width, i.height, size.0, size.1)?;
    let mut plane = vec![0.0; (size.0 * size.1) as usize];
    builder.fill(&CameraGeometry::new(camera, pose), &letterbox, &mut plane)?;
    Ok(plane)
}

pub(super) fn s_planes_command(args: &SPlanesArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let error = args.pose_error.pose_error();
    error.check()?;
    let copies: Vec<Option<PoseError>> = match (args.pose_copies, error.is_none()) {
        (None, true) => vec![None],
        (Some(copies), false) if copies > 0 => (0..copies)
            .map(|k| {
                Some(PoseError {
                    noise: error.noise.map(|n| PoseNoise {
                        seed: n.seed.wrapping_add(u64::from(k)),
                        ..n
                    }),
                    ..error
                })
            })
            .collect(),
        (Some(_), false) => anyhow::bail!("--pose-copies must be at least 1"),
        (Some(_), true) => anyhow::bail!("--pose-copies needs a pose error (--pitch-error-deg, --pose-noise-seed …)"),
        (None, false) => anyhow::bail!(
            "a pose error needs --pose-copies K: the perturbed planes go to NAME.s.pose0.npy …, the exact NAME.s.npy stays"
        ),
    };
    let split = args.split.as_ref().map(|s| args.dir.join("images").join(s));
    if let Some(folder) = &split {
        anyhow::ensure!(folder.is_dir(), "no split folder {}", folder.display());
    }
    let mut builder = SChannelBuilder::default();
    let (mut written, mut skipped) = (0, 0);
    let chosen = entries(&args.dir)?.into_iter().filter(|e| {
        split
            .as_ref()
            .is_none_or(|folder| e.image.starts_with(folder))
    });
    for (index, entry) in chosen.enumerate() {
        let name = entry.image.display().to_string();
        let camera = load_camera(&entry.sidecar)
            .with_context(|| format!("{name}: camera ({})", entry.sidecar.display()))?;
        let pose = match load_pose(&entry.sidecar) {
            Ok(pose) => pose,
            Err(_) if args.skip_missing_pose => {
                skipped += 1;
                continue;
            }
            Err(error) => {
                return Err(anyhow::Error::from(error).context(format!(
                    "{name}: no pose in {}, so no S (--skip-missing-pose leaves such frames out)",
                    entry.sidecar.display()
                )))
            }
        };
        for (k, error) in copies.iter().enumerate() {
            let (pose, path) = match error {
                None => (pose, s_plane_path(&entry.image)),
                Some(error) => (
                    error
                        .apply(&pose, index)
                        .with_context(|| format!("{name}: pose with the error, copy {k}"))?,
                    s_pose_plane_path(&entry.image, k),
                ),
            };
            let plane = s_plane(&mut builder, camera, pose, args.size)
                .with_context(|| format!("{name}: S plane"))?;
            crate::npy::write_f32(&path, args.size.0 as usize, args.size.1 as usize, &plane)?;
            written += 1;
        }
    }
    let names = if args.pose_copies.is_some() {
        "NAME.s.poseK.npy"
    } else {
        "NAME.s.npy"
    };
    writeln!(
        out,
        "{}: {written} S planes at {}×{} ({names}), {skipped} frames without a pose left out",
        args.dir.display(),
        args.size.0,
        args.size.1
    )?;
    Ok(())
}

/// `NAME.png` → `NAME.s.poseK.npy`: the S plane of pose-error copy `k`.
pub fn s_pose_plane_path(image: &Path, k: usize) -> PathBuf {
    image.with_extension(format!("s.pose{k}.npy"))
}

/// `NAME.png` → `NAME.s.npy`.
pub fn s_plane_path(image: &Path) -> PathBuf {
    image.with_extension("s.npy")
}
