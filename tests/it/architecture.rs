//! The layout the code keeps, checked on its sources: core files stay
//! short enough to read whole (at most 600 lines, the obstacle module's
//! public surface at most 400), the obstacle stages import no driver, and
//! the host's top-level modules import each other without a circle.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Every `.rs` file below `dir`, in name order.
fn sources(dir: &Path) -> Vec<PathBuf> {
    let mut files = Vec::new();
    let mut pending = vec![dir.to_owned()];
    while let Some(dir) = pending.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                pending.push(path);
            } else if path.extension().is_some_and(|e| e == "rs") {
                files.push(path);
            }
        }
    }
    files.sort();
    files
}

/// The lines of `path` that are code: comments and doc comments dropped.
fn code_lines(path: &Path) -> Vec<String> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter(|line| !line.trim_start().starts_with("//"))
        .map(str::to_owned)
        .collect()
}

#[test]
fn core_files_stay_short() {
    let mut long = Vec::new();
    for path in sources(&root().join("core/src")) {
        let lines = std::fs::read_to_string(&path).unwrap().lines().count();
        let limit = if path.ends_with("core/src/obstacle/mod.rs") {
            400
        } else {
            600
        };
        if lines > limit {
            long.push(format!(
                "{} ({lines} lines, at most {limit})",
                path.display()
            ));
        }
    }
    assert!(long.is_empty(), "{long:#?}");
}

#[test]
fn obstacle_stages_import_no_driver() {
    let stages = root().join("core/src/obstacle/stages");
    let files = sources(&stages);
    assert!(files.len() >= 6, "{files:?}");
    for path in files {
        for (index, line) in code_lines(&path).iter().enumerate() {
            assert!(
                !line.contains("drivers"),
                "{}:{}: a stage reaches back to a driver: {line}",
                path.display(),
                index + 1
            );
        }
    }
}

/// The `crate::NAME` paths of each top-level host module (a file
/// `host/src/NAME.rs` or a folder `host/src/NAME/`), comments left out.
fn host_imports() -> BTreeMap<String, BTreeSet<String>> {
    let src = root().join("host/src");
    let mut imports: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for path in sources(&src) {
        let first = path
            .strip_prefix(&src)
            .unwrap()
            .components()
            .next()
            .unwrap();
        let module = first.as_os_str().to_str().unwrap().trim_end_matches(".rs");
        if module == "lib" || module == "main" {
            continue;
        }
        let used = imports.entry(module.to_owned()).or_default();
        for line in code_lines(&path) {
            for (at, _) in line.match_indices("crate::") {
                let name: String = line[at + "crate::".len()..]
                    .chars()
                    .take_while(|c| c.is_ascii_lowercase() || *c == '_' || c.is_ascii_digit())
                    .collect();
                if !name.is_empty() && name != module {
                    used.insert(name);
                }
            }
        }
    }
    imports
}

#[test]
fn host_modules_import_without_a_circle() {
    let imports = host_imports();
    assert!(imports.len() >= 10, "{imports:?}");
    // Depth-first search for a back edge; the path to it is the circle.
    fn visit<'a>(
        module: &'a str,
        imports: &'a BTreeMap<String, BTreeSet<String>>,
        path: &mut Vec<&'a str>,
        done: &mut BTreeSet<&'a str>,
    ) -> Option<Vec<String>> {
        if let Some(at) = path.iter().position(|m| *m == module) {
            let mut circle: Vec<String> = path[at..].iter().map(|m| m.to_string()).collect();
            circle.push(module.to_owned());
            return Some(circle);
        }
        if !done.insert(module) {
            return None;
        }
        path.push(module);
        for next in imports.get(module).into_iter().flatten() {
            if let Some(circle) = visit(next, imports, path, done) {
                return Some(circle);
            }
        }
        path.pop();
        None
    }
    let mut done = BTreeSet::new();
    for module in imports.keys() {
        let circle = visit(module, &imports, &mut Vec::new(), &mut done);
        assert!(
            circle.is_none(),
            "import circle: {}",
            circle.unwrap().join(" → ")
        );
    }
}
