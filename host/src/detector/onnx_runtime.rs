//! ONNX Runtime, loaded at run time (`ort`'s `load-dynamic`): the shared
//! library comes from `ORT_DYLIB_PATH`, or from the `onnxruntime` Python
//! wheel (`onnxruntime/capi/libonnxruntime.so.<version>`) that `scripts/setup`
//! installs. A missing or too old library is a clear error, not a panic at
//! the first call.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// Why ONNX Runtime could not be loaded.
#[derive(Debug, thiserror::Error, Clone)]
pub enum RuntimeError {
    /// No library found.
    #[error(
        "ONNX Runtime not found: install it with `python3 -m pip install onnxruntime` (1.31 or newer), \
         or point ORT_DYLIB_PATH at libonnxruntime.so ({0})"
    )]
    NotFound(String),
    /// The library failed to load or is too old for this build.
    #[error("cannot load ONNX Runtime from {path}: {reason} (pitchvision needs 1.31 or newer)")]
    Load {
        /// The library.
        path: String,
        /// The loader's message.
        reason: String,
    },
}

/// The newest `libonnxruntime.so*` in a directory.
fn library_in(dir: &Path) -> Option<PathBuf> {
    let mut found: Vec<PathBuf> = std::fs::read_dir(dir)
        .ok()?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name().and_then(|n| n.to_str()).is_some_and(|n| {
                n.starts_with("libonnxruntime.so")
                    || n.starts_with("libonnxruntime.") && n.ends_with(".dylib")
            })
        })
        .collect();
    found.sort();
    found.pop()
}

/// Finds the ONNX Runtime shared library.
pub fn find_library() -> Result<PathBuf, RuntimeError> {
    if let Some(path) = std::env::var_os("ORT_DYLIB_PATH") {
        let path = PathBuf::from(path);
        return if path.is_file() {
            Ok(path)
        } else {
            Err(RuntimeError::NotFound(format!(
                "ORT_DYLIB_PATH={} is not a file",
                path.display()
            )))
        };
    }
    // Ask the Python that has the wheel where it lives.
    for python in ["python3", "python"] {
        let output = std::process::Command::new(python)
            .args([
                "-c",
                "import onnxruntime, os; print(os.path.dirname(onnxruntime.__file__))",
            ])
            .output();
        if let Ok(output) = output {
            if output.status.success() {
                let dir =
                    PathBuf::from(String::from_utf8_lossy(&output.stdout).trim()).join("capi");
                if let Some(library) = library_in(&dir) {
                    return Ok(library);
                }
            }
        }
    }
    Err(RuntimeError::NotFound(
        "no onnxruntime Python package found".into(),
    ))
}

static ENVIRONMENT: OnceLock<Result<ort::environment::Environment, RuntimeError>> = OnceLock::new();

/// The process-wide ONNX Runtime environment, created on first use.
pub fn environment() -> Result<&'static ort::environment::Environment, RuntimeError> {
    ENVIRONMENT
        .get_or_init(|| {
            let path = find_library()?;
            let load = |reason: String| RuntimeError::Load {
                path: path.display().to_string(),
                reason,
            };
            log::debug!("loading ONNX Runtime from {}", path.display());
            ort::init_from(&path)
                .map_err(|e| load(e.to_string()))?
                .with_name("pitchvision")
                .build()
                .map_err(|e| load(e.to_string()))
        })
        .as_ref()
        .map_err(Clone::clone)
}
