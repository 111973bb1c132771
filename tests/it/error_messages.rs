//! Bad input on the command line: each case is an error (not a panic) whose
//! message names what is wrong once, with no clause repeated along the
//! error's chain of causes.

use std::path::Path;

use pitchvision_host::cli::run_with_args;
use pitchvision_testkit::fixture;

/// The error of a command line, as `main` prints it.
fn error_of(args: &[&str]) -> String {
    let mut out = Vec::new();
    let mut full = vec!["pitchvision"];
    full.extend_from_slice(args);
    match run_with_args(full, &mut out) {
        Ok(()) => panic!("{args:?} succeeded"),
        Err(error) => format!("{error:#}"),
    }
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path.display().to_string()
}

#[test]
fn no_message_repeats_a_clause() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let frame = fixture("frames/robots_near_640x480.png")
        .display()
        .to_string();
    let sidecar = fixture("frames/robots_near_640x480.json")
        .display()
        .to_string();
    let camera = fixture("cameras/wide_640x480.yaml").display().to_string();
    let pose = fixture("poses/walking.json").display().to_string();
    let below = write(
        d,
        "below.json",
        r#"{"height_m": -1, "pitch_deg": 30, "roll_deg": 0, "yaw_deg": 0}"#,
    );
    let missing_field = write(d, "missing.json", r#"{"height_m": 0.5, "pitch_deg": 30}"#);
    let truncated = write(d, "truncated.json", r#"{"height_m": 0.5, "pitch_"#);
    let not_png = write(d, "not.png", "garbage, not a PNG");
    let non_rigid = write(
        d,
        "scaled.json",
        r#"{"camera_to_ground": [[2,0,0,0],[0,2,0,0],[0,0,2,0.5],[0,0,0,1]]}"#,
    );
    let bad_yaml = write(d, "bad.yaml", "image_width: [unclosed\n");
    let skew = write(
        d,
        "skew.yaml",
        "image_width: 640\nimage_height: 480\ncamera_matrix: {rows: 3, cols: 3, data: [500, 3, 319.5, 0, 500, 239.5, 0, 0, 1]}\n\
         distortion_model: none\ndistortion_coefficients: {rows: 1, cols: 0, data: []}\n",
    );
    let rational = write(
        d,
        "rational.yaml",
        "image_width: 640\nimage_height: 480\ncamera_matrix: {rows: 3, cols: 3, data: [500, 0, 319.5, 0, 500, 239.5, 0, 0, 1]}\n\
         distortion_model: rational_polynomial\ndistortion_coefficients: {rows: 1, cols: 8, data: [0, 0, 0, 0, 0, 0, 0, 0]}\n",
    );
    let unknown_key = write(d, "unknown.toml", "opening_radiuss = 2\n");
    let bad_mode = write(d, "mode.toml", "[green]\nmode = \"sometimes\"\n");
    let scale = |camera: &str, pose: &str| {
        error_of(&[
            "scale-map",
            "--camera",
            camera,
            "--pose",
            pose,
            "--out",
            &d.join("S.npy").display().to_string(),
        ])
    };
    let obstacles = |config: &str| {
        error_of(&[
            "obstacles",
            &frame,
            "--camera",
            &sidecar,
            "--pose",
            &sidecar,
            "--config",
            config,
        ])
    };
    let cases = [
        scale("/nope.yaml", &pose),
        scale(&camera, "/nope.json"),
        scale(&camera, &below),
        scale(&camera, &missing_field),
        scale(&camera, &truncated),
        scale(&camera, &non_rigid),
        scale(&bad_yaml, &pose),
        scale(&skew, &pose),
        scale(&rational, &pose),
        error_of(&[
            "scale-map",
            "--camera",
            &camera,
            "--pose",
            &pose,
            "--out",
            "S.npy",
            "--line-width-m",
            "-1",
        ]),
        obstacles(&unknown_key),
        obstacles(&bad_mode),
        obstacles("/nope.toml"),
        error_of(&[
            "obstacles",
            &not_png,
            "--camera",
            &sidecar,
            "--pose",
            &sidecar,
        ]),
        error_of(&[
            "scale-map",
            "--camera",
            &camera,
            "--pose",
            &pose,
            "--out",
            "/nope/dir/S.npy",
        ]),
        error_of(&[
            "obstacles",
            "/nope.png",
            "--camera",
            &sidecar,
            "--pose",
            &sidecar,
        ]),
        error_of(&[
            "detect",
            &frame,
            "--model",
            "/nope.onnx",
            "--camera",
            &sidecar,
            "--pose",
            &sidecar,
        ]),
        error_of(&[
            "detect",
            &frame,
            "--model",
            "/nope.onnx",
            "--camera",
            &sidecar,
            "--pose",
            &sidecar,
            "--containment",
            "-0.5",
        ]),
        error_of(&[
            "eval",
            "--predictions",
            "/nope.json",
            "--dataset",
            "/nope",
            "--height-scale",
            "-1",
        ]),
    ];
    for message in &cases {
        let clauses: Vec<&str> = message.split(": ").collect();
        for (i, clause) in clauses.iter().enumerate() {
            assert!(
                !clauses[i + 1..].contains(clause),
                "{clause:?} repeats in {message:?}"
            );
        }
    }
    // The range check speaks for a negative number.
    assert!(cases[9].contains("line-width-m"), "{}", cases[9]);
    assert!(cases[2].contains("above the field"), "{}", cases[2]);
    assert!(cases[17].contains("--containment"), "{}", cases[17]);
    assert!(cases[18].contains("--height-scale"), "{}", cases[18]);
    // The decoder's and the writer's causes, each said once (the clause
    // check above), and named.
    assert!(cases[13].contains("Invalid PNG signature"), "{}", cases[13]);
    assert!(cases[14].contains("/nope/dir/S.npy"), "{}", cases[14]);
    // A YAML error names where it is.
    assert!(cases[6].contains("line 1"), "{}", cases[6]);
}
