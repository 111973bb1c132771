//! `pitchvision run --view` as a user runs it: the binary replays a fixture
//! frame in a loop and serves the live view; the endpoints answer over
//! HTTP, a bad config is refused with the CLI's message while the old one
//! keeps running, and headless Chromium loads the page, which checks that
//! the overlay is drawn and that a threshold set through its form changes
//! the next frame's green mask.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

const FRAME: &str = "robots_near_640x480";

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../fixtures/frames")
}

/// The binary serving the view of one fixture frame, replayed in a loop,
/// and its address; killed when dropped.
struct Served {
    child: Child,
    address: String,
    _dir: tempfile::TempDir,
}

impl Drop for Served {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn serve() -> Served {
    let dir = tempfile::tempdir().unwrap();
    for extension in ["png", "json"] {
        let name = format!("{FRAME}.{extension}");
        std::fs::copy(fixtures().join(&name), dir.path().join(&name)).unwrap();
    }
    let mut child = Command::new(env!("CARGO_BIN_EXE_pitchvision"))
        .args(["run", "--source"])
        .arg(dir.path())
        .args(["--view", "127.0.0.1:0", "--loop", "--overlay-every", "0"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    let address = loop {
        line.clear();
        assert!(
            stderr.read_line(&mut line).unwrap() > 0,
            "the view never said its address"
        );
        if let Some(url) = line.trim().strip_prefix("view: http://") {
            break url.trim_end_matches('/').to_owned();
        }
    };
    // Keep reading stderr so that the binary never blocks on it.
    std::thread::spawn(move || std::io::copy(&mut stderr, &mut std::io::sink()));
    Served {
        child,
        address,
        _dir: dir,
    }
}

fn request(address: &str, method: &str, path: &str, body: &[u8]) -> (u16, Vec<u8>) {
    let (status, _, body) =
        pitchvision_host::view::http::request(address, method, path, body).unwrap();
    (status, body)
}

fn text(bytes: Vec<u8>) -> String {
    String::from_utf8(bytes).unwrap()
}

#[test]
fn the_endpoints_answer_and_a_bad_config_keeps_the_old_one_running() {
    let served = serve();
    let address = served.address.as_str();
    let (status, page) = request(address, "GET", "/", b"");
    assert_eq!(status, 200);
    assert!(text(page).contains("<title>pitchvision live view</title>"));
    // A long poll: answered when the first frame is ready for a page.
    let (status, _) = request(address, "GET", "/api/stats?after=0", b"");
    assert_eq!(status, 200);
    let (status, jpeg) = request(address, "GET", "/frame.jpg", b"");
    assert_eq!(status, 200);
    let image = image::load_from_memory(&jpeg).unwrap();
    assert_eq!((image.width(), image.height()), (640, 480));
    let (status, stats) = request(address, "GET", "/api/stats", b"");
    assert_eq!(status, 200);
    let stats: serde_json::Value = serde_json::from_slice(&stats).unwrap();
    assert!(stats["processed"].as_u64().unwrap() >= 1);
    assert_eq!(stats["last"]["frame"], FRAME);
    let (_, running) = request(address, "GET", "/api/config", b"");

    // The CLI's message for the same bad file, after its "detector config
    // PATH: " prefix, is the view's answer.
    let bad = "[green]\nv_max = 256\n";
    let dir = tempfile::tempdir().unwrap();
    let bad_file = dir.path().join("bad.toml");
    std::fs::write(&bad_file, bad).unwrap();
    let frame = fixtures().join(format!("{FRAME}.png"));
    let sidecar = fixtures().join(format!("{FRAME}.json"));
    let cli = Command::new(env!("CARGO_BIN_EXE_pitchvision"))
        .arg("obstacles")
        .arg(&frame)
        .arg("--camera")
        .arg(&sidecar)
        .arg("--pose")
        .arg(&sidecar)
        .arg("--config")
        .arg(&bad_file)
        .output()
        .unwrap();
    assert!(!cli.status.success());
    let cli_error = text(cli.stderr);
    let (status, answer) = request(address, "PUT", "/api/config", bad.as_bytes());
    assert_eq!(status, 400);
    let answer = text(answer);
    assert_eq!(answer.lines().count(), 1, "{answer}");
    assert!(
        cli_error
            .trim_end()
            .ends_with(&format!(": {}", answer.trim_end())),
        "CLI: {cli_error:?}, view: {answer:?}"
    );
    assert_eq!(request(address, "GET", "/api/config", b"").1, running);
    let (_, stats) = request(address, "GET", "/api/stats", b"");
    let stats: serde_json::Value = serde_json::from_slice(&stats).unwrap();
    assert_eq!(stats["config_changes"], 0);
    // Oversized: refused unread.
    let huge = vec![b'#'; 64 * 1024 + 1];
    assert_eq!(request(address, "PUT", "/api/config", &huge).0, 413);
    // Nothing is read by a path from the request.
    for path in [
        "/../Cargo.toml",
        "/stage/../../Cargo.toml.png",
        "/fixtures/frames",
    ] {
        assert_eq!(request(address, "GET", path, b"").0, 404, "{path}");
    }
}

fn chromium() -> Option<PathBuf> {
    ["chromium", "chromium-browser"].iter().find_map(|name| {
        let found = Command::new("sh")
            .args(["-c", &format!("command -v {name}")])
            .output()
            .ok()?;
        found
            .status
            .success()
            .then(|| PathBuf::from(text(found.stdout).trim()))
    })
}

#[test]
fn the_page_in_headless_chromium_draws_the_overlay_and_its_form_changes_the_next_mask() {
    let Some(chromium) = chromium() else {
        println!(
            "SKIPPED: no chromium on this machine (`scripts/setup --browser` installs Debian's \
             chromium); the page's browser test did not run"
        );
        return;
    };
    let served = serve();
    let url = format!("http://{}/?selftest", served.address);
    let output = Command::new(&chromium)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-dev-shm-usage",
            "--virtual-time-budget=20000",
            "--dump-dom",
        ])
        .arg(&url)
        .output()
        .unwrap();
    let dom = text(output.stdout);
    let result = dom
        .split("<pre id=\"selftest\">")
        .nth(1)
        .and_then(|rest| rest.split("</pre>").next())
        .unwrap_or_else(|| panic!("no self-test result in the page: {dom}"));
    println!("{result}");
    let value = |key: &str| -> f64 {
        result
            .split_whitespace()
            .find_map(|word| word.strip_prefix(&format!("{key}=")))
            .unwrap_or_else(|| panic!("{key} missing in {result:?}"))
            .parse()
            .unwrap()
    };
    // The overlay marks the walkable ground, the points and the objects:
    // far more than JPEG's error, on 640 × 480.
    assert!(value("overlay_marked") > 3000.0, "{result}");
    // Before: the field model calls most of the ground green; after the
    // form set fixed hues 179–180, almost nothing (the red of a robot).
    assert!(value("green_before") > 0.4, "{result}");
    assert!(value("green_after") < 0.01, "{result}");
    let (_, config) = request(&served.address, "GET", "/api/config", b"");
    let config = text(config);
    assert!(
        config.contains("mode = \"fixed\"") && config.contains("h_min = 179"),
        "{config}"
    );
}
