//! Helpers shared by the integration tests: where the reference data lives,
//! how its tensors are parsed, how values are compared, and how the `drl`
//! binary is run.
#![allow(dead_code)]

use drl::autograd::Tensor;
use serde_json::Value;
use std::path::{Path, PathBuf};

/// The PyTorch fixtures: `$DRL_FIXTURES_DIR`, or the in-repo copy.
pub fn fixtures_dir() -> PathBuf {
    data_dir("DRL_FIXTURES_DIR", "tests/data/fixtures")
}

/// The Gymnasium parity data: `$DRL_PARITY_DIR`, or the in-repo copy.
pub fn parity_dir() -> PathBuf {
    data_dir("DRL_PARITY_DIR", "tests/data/parity")
}

/// Gymnasium's toy-text episodes: `$DRL_TOYTEXT_PARITY_DIR`, or the in-repo
/// copy (recorded by `tests/data/toy_text/make_toy_text_parity.py`).
pub fn toy_text_dir() -> PathBuf {
    data_dir("DRL_TOYTEXT_PARITY_DIR", "tests/data/toy_text")
}

fn data_dir(var: &str, default: &str) -> PathBuf {
    match std::env::var_os(var) {
        Some(dir) => PathBuf::from(dir),
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join(default),
    }
}

/// Every file under `dir` (recursively) whose name is `name`, sorted.
pub fn find_files(dir: &Path, name: &str) -> Vec<PathBuf> {
    files_where(dir, |f| f == name)
}

/// Every file under `dir` (recursively) whose name passes `keep`, sorted.
fn files_where(dir: &Path, keep: impl Fn(&str) -> bool) -> Vec<PathBuf> {
    let mut found = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.file_name().is_some_and(|f| keep(&f.to_string_lossy())) {
                found.push(p);
            }
        }
    }
    found.sort();
    found
}

/// Reads a JSON file (floats parsed with correct rounding).
pub fn read_json(path: &Path) -> Value {
    let text =
        std::fs::read_to_string(path).unwrap_or_else(|e| panic!("reading {}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("parsing {}: {e}", path.display()))
}

/// A fixture tensor object `{"shape": [...], "data": [...]}` as f64.
pub fn tensor(v: &Value) -> Tensor<f64> {
    let shape: Vec<usize> = v["shape"]
        .as_array()
        .expect("shape")
        .iter()
        .map(|d| d.as_u64().unwrap() as usize)
        .collect();
    let data: Vec<f64> = v["data"]
        .as_array()
        .expect("data")
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    Tensor::from_vec(&shape, data).expect("fixture tensor")
}

/// A fixture integer tensor (`"dtype": "i64"`) as indices.
pub fn indices(v: &Value) -> Vec<usize> {
    assert_eq!(v["dtype"], "i64", "expected an integer tensor");
    v["data"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| usize::try_from(x.as_i64().unwrap()).expect("non-negative index"))
        .collect()
}

/// Asserts |got − want| ≤ rtol·|want| + atol elementwise, naming the first miss.
pub fn assert_close(what: &str, got: &[f64], want: &[f64], rtol: f64, atol: f64) {
    assert_eq!(
        got.len(),
        want.len(),
        "{what}: {} values, expected {}",
        got.len(),
        want.len()
    );
    for (i, (&g, &w)) in got.iter().zip(want).enumerate() {
        assert!(
            (g - w).abs() <= rtol * w.abs() + atol,
            "{what}[{i}]: got {g:e}, want {w:e} (diff {:e})",
            (g - w).abs()
        );
    }
}

/// The fixtures README's f64 tolerance: 1e-9 relative + 1e-10 absolute.
pub fn assert_close_f64(what: &str, got: &[f64], want: &[f64]) {
    assert_close(what, got, want, 1e-9, 1e-10);
}

/// Every file under `dir` (recursively) whose name ends with `suffix`, sorted.
pub fn files_ending_with(dir: &Path, suffix: &str) -> Vec<PathBuf> {
    files_where(dir, |f| f.ends_with(suffix))
}

/// Every fixture document of `format` under the fixtures directory, found by
/// its `"format"` field whatever the file is called (a document without the
/// field counts by name: `<format>.json`, or `*_io.json` for `interop`).
pub fn fixture_docs(format: &str) -> Vec<(PathBuf, Value)> {
    files_ending_with(&fixtures_dir(), ".json")
        .into_iter()
        .filter_map(|path| {
            let doc = read_json(&path);
            let matches = match doc.get("format").and_then(Value::as_str) {
                Some(f) => f == format,
                None => {
                    let stem = path.file_stem().unwrap().to_string_lossy();
                    stem == format || (format == "interop" && stem.ends_with("_io"))
                }
            };
            matches.then_some((path, doc))
        })
        .collect()
}

/// The `cases` of section `section` over all `docs`, each with its file.
pub fn section_cases<'a>(
    docs: &'a [(PathBuf, Value)],
    section: &str,
) -> Vec<(&'a Path, &'a Value)> {
    docs.iter()
        .flat_map(|(path, doc)| {
            doc[section]["cases"]
                .as_array()
                .into_iter()
                .flatten()
                .map(move |case| (path.as_path(), case))
        })
        .collect()
}

/// Every JSON line of every `*.jsonl` file under `dir`: (file, line number, record).
pub fn jsonl_records(dir: &Path) -> Vec<(PathBuf, usize, Value)> {
    let mut records = Vec::new();
    for path in files_ending_with(dir, ".jsonl") {
        let text = std::fs::read_to_string(&path)
            .unwrap_or_else(|e| panic!("reading {}: {e}", path.display()));
        for (i, line) in text.lines().enumerate() {
            if line.trim().is_empty() {
                continue;
            }
            let record = serde_json::from_str(line)
                .unwrap_or_else(|e| panic!("{} line {}: {e}", path.display(), i + 1));
            records.push((path.clone(), i + 1, record));
        }
    }
    records
}

/// Every `*.json` document under `dir` for which `is_kind` holds.
pub fn json_docs_where(dir: &Path, is_kind: impl Fn(&Value) -> bool) -> Vec<(PathBuf, Value)> {
    files_ending_with(dir, ".json")
        .into_iter()
        .map(|path| {
            let doc = read_json(&path);
            (path, doc)
        })
        .filter(|(_, doc)| is_kind(doc))
        .collect()
}

/// A test whose kind of record the data set lacks: a note when the suite
/// still has records of some other kind (`suite_has_any`), a failure when it
/// has none at all, so that an empty or foreign data set cannot pass.
pub fn skip_or_fail(dir: &Path, missing: &str, suite_has_any: bool) {
    assert!(
        suite_has_any,
        "{}: no usable records of any kind this suite checks (this test needs {missing})",
        dir.display()
    );
    eprintln!(
        "note: skipped: {} has no {missing}; other kinds of record are checked",
        dir.display()
    );
}

/// A fresh, empty directory for one test, named `prefix-name`.
pub fn scratch(prefix: &str, name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("{prefix}-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs the `drl` binary with `args` in `cwd`.
pub fn drl(cwd: &Path, args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_drl"))
        .args(args)
        .current_dir(cwd)
        .env_remove("RUST_BACKTRACE")
        .output()
        .expect("the drl binary runs")
}

/// Asserts that a run of the binary succeeded; its (stdout, stderr).
pub fn succeeded(out: std::process::Output) -> (String, String) {
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    );
    assert!(
        out.status.success(),
        "exit {:?}\n{stdout}\n{stderr}",
        out.status.code()
    );
    (stdout, stderr)
}
