//! The external checkers the tests run, and the suite's one policy when one is missing: the
//! test fails loudly, with a message naming what to install. Nothing is skipped: a check
//! that silently does not run passes without meaning anything. `scripts/setup.sh` installs
//! every one of them:
//!
//! - `ffmpeg` and `ffprobe` (Debian package `ffmpeg`): make the test clips, read frame types;
//! - `python3` (Debian package `python3`; standard library only): the independent `.fis`
//!   evaluator `tests/suite/support/fis_eval.py`;
//! - Node.js, always started through `scripts/node` ([`node_command`]): the node on PATH
//!   (Debian package `nodejs`) when playwright-core accepts it, else the Node.js 22 that
//!   `scripts/setup.sh` installs in `.tools/node` (Debian 12's Node 18 is too old for
//!   playwright-core); with the npm package `gltf-validator` (`npm ci`, from
//!   `package-lock.json`), it runs the Khronos glTF validator, `scripts/validate-gltf.mjs`;
//! - `blender` (Debian packages `blender` and `python3-numpy`): renders rigged glTF files
//!   as users see them (`scripts/blender_render.py`), and runs the Blender add-on's tests
//!   (`integrations/blender/tests/test_addon.py`, which also makes a clip with `ffmpeg`);
//! - `chromium` (Debian package `chromium`) and the npm package `playwright-core`: the
//!   browser tests, Node scripts in `tests/browser/` run by [`browser_script`].

use serde_json::Value;
use std::path::Path;
use std::process::{Child, Command, ExitStatus, Output};

use super::root;

/// What to install for each external program, for the failure message.
fn install_hint(program: &str) -> &'static str {
    match program {
        "ffmpeg" | "ffprobe" => "the ffmpeg CLI (Debian package `ffmpeg`)",
        "python3" => "Python 3 (Debian package `python3`; only its standard library is used)",
        "node" => {
            "Node.js 20 or later, as playwright-core wants (Debian package `nodejs` when it is \
             new enough, else the Node.js 22 that scripts/setup.sh puts in .tools/node)"
        }
        "blender" => "Blender 3.4 with numpy (Debian packages `blender` and `python3-numpy`)",
        "chromium" => "Debian's chromium (Debian package `chromium`)",
        _ => "it",
    }
}

/// Fails the test: `program` could not be started.
fn missing(cmd: &Command, e: std::io::Error) -> ! {
    let program = cmd.get_program().to_string_lossy().into_owned();
    // `scripts/node` is started by its path; its hint is Node's.
    let name = Path::new(&program)
        .file_name()
        .map_or(program.clone(), |n| n.to_string_lossy().into_owned());
    panic!(
        "cannot run `{program}` ({e}): the tests need {}; run scripts/setup.sh to install it",
        install_hint(&name)
    )
}

/// Starts `cmd`, failing the test with an install hint when its program is missing.
pub fn spawn(cmd: &mut Command) -> Child {
    cmd.spawn().unwrap_or_else(|e| missing(cmd, e))
}

/// Runs `cmd` to completion and returns its output (failing when the program is missing).
pub fn output(cmd: &mut Command) -> Output {
    cmd.output().unwrap_or_else(|e| missing(cmd, e))
}

/// Runs `cmd` to completion and returns its exit status (failing when it is missing).
pub fn status(cmd: &mut Command) -> ExitStatus {
    cmd.status().unwrap_or_else(|e| missing(cmd, e))
}

/// Runs the Khronos validator through `scripts/validate-gltf.mjs` on `file`: its exit
/// status and its JSON report. Fails when Node.js or the npm package is missing, or when the
/// script prints no JSON.
pub fn khronos_report(file: &Path) -> (ExitStatus, Value) {
    let module = root().join("node_modules/gltf-validator");
    assert!(
        module.exists(),
        "node_modules/gltf-validator is missing: run scripts/setup.sh (it runs `npm ci` in {}; \
         needs Node.js and npm)",
        root().display()
    );
    let out = output(
        node_command()
            .arg(root().join("scripts/validate-gltf.mjs"))
            .arg(file),
    );
    let report: Value = serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "validator printed no JSON ({e}); stderr: {}",
            String::from_utf8_lossy(&out.stderr)
        )
    });
    (out.status, report)
}

/// The Khronos validator finds neither errors nor warnings in `file`; returns its report.
pub fn khronos_validate(file: &Path) -> Value {
    let (status, report) = khronos_report(file);
    let issues = &report["issues"];
    let errors: Vec<&Value> = issues["messages"]
        .as_array()
        .map(|m| m.iter().filter(|m| m["severity"] == 0).collect())
        .unwrap_or_default();
    assert!(
        status.success() && issues["numErrors"] == 0,
        "Khronos validator found errors in {}: {errors:#?}",
        file.display()
    );
    // Warnings are not tolerated either: they are what viewers trip on.
    assert_eq!(
        issues["numWarnings"],
        0,
        "validator warnings in {}: {:#?}",
        file.display(),
        issues["messages"]
    );
    report
}

/// The `ffmpeg` CLI with the given arguments, quiet and overwriting; fails unless it succeeds.
pub fn ffmpeg(args: &[&str]) {
    let ok = status(
        Command::new("ffmpeg")
            .args(["-hide_banner", "-loglevel", "error", "-y"])
            .args(args),
    );
    assert!(ok.success(), "ffmpeg {args:?} failed");
}

/// Runs `scripts/blender_render.py` on a list of jobs (its file documents them) in one
/// headless Blender; fails the test with Blender's last lines when it fails.
pub fn blender_render(dir: &Path, jobs: &Value) {
    let jobs_file = dir.join("jobs.json");
    std::fs::write(&jobs_file, serde_json::to_vec(jobs).expect("JSON")).expect("writes the jobs");
    let out = output(&mut blender_command(&jobs_file));
    let stdout = String::from_utf8_lossy(&out.stdout);
    let tail: Vec<&str> = stdout.lines().rev().take(20).collect();
    assert!(out.status.success(), "blender failed: {}", tail.join("\n"));
}

/// Headless Blender (factory settings, Python errors as its exit status) running
/// `scripts/blender_render.py` on the jobs in `jobs_file`. The Blender tests and the render
/// bench's baseline both start it this way.
pub fn blender_command(jobs_file: &Path) -> Command {
    let mut cmd = blender_python(&root().join("scripts/blender_render.py"));
    cmd.arg(jobs_file);
    cmd
}

/// Headless Blender (factory settings, Python errors as its exit status) running the
/// Python `script`; the script's own arguments follow (after the `--` given here).
pub fn blender_python(script: &Path) -> Command {
    let mut cmd = Command::new("blender");
    cmd.args([
        "-b",
        "--factory-startup",
        "--python-exit-code",
        "1",
        "--python",
    ])
    .arg(script)
    .arg("--");
    cmd
}

/// Runs the browser test `tests/browser/NAME` (a Node script driving Debian's chromium with
/// playwright-core, through `tests/browser/browser.mjs`) with `args`, and returns its
/// output. Fails with an install hint when chromium or the npm package is missing; the
/// caller asserts on the exit status and on what the script printed.
pub fn browser_script(name: &str, args: &[&str]) -> Output {
    output(&mut browser_command(name, args))
}

/// [`browser_script`] started with standard input and output piped (standard error is the
/// test's), for a test that talks with the script while it runs.
pub fn browser_child(name: &str, args: &[&str]) -> Child {
    spawn(
        browser_command(name, args)
            .stdin(std::process::Stdio::piped())
            .stdout(std::process::Stdio::piped()),
    )
}

/// The Node.js the tests run: `scripts/node`, which picks the project-local Node.js in
/// `.tools/node` when `scripts/setup.sh` installed one (the node on PATH being too old for
/// playwright-core), else the node on PATH.
fn node_command() -> Command {
    Command::new(root().join("scripts/node"))
}

/// The Node.js command of a browser test, after checking that chromium and playwright-core
/// are there.
fn browser_command(name: &str, args: &[&str]) -> Command {
    let module = root().join("node_modules/playwright-core");
    assert!(
        module.is_dir(),
        "{} is missing: the browser tests need the npm package playwright-core; run scripts/setup.sh",
        module.display()
    );
    let chromium = std::env::var("CHROMIUM").unwrap_or_else(|_| "/usr/bin/chromium".into());
    assert!(
        Path::new(&chromium).exists(),
        "{chromium} is missing: the browser tests need {}; run scripts/setup.sh",
        install_hint("chromium")
    );
    let mut cmd = node_command();
    cmd.arg(root().join("tests/browser").join(name))
        .args(args)
        .current_dir(root());
    cmd
}
