//! The Blender add-on (`integrations/blender/elumination/`, issue 20) in Debian's Blender
//! 3.4, headless, against the `elum` cargo built for the tests: one Blender runs
//! `integrations/blender/tests/test_addon.py`, which installs the add-on into a temporary
//! user scripts directory (from the zip `scripts/blender-addon-zip.sh` builds, then from the
//! repository's folder) and runs its tests on a .blend built from the Blender-made room
//! `fixtures/scenes/default-set/default-set-lamp.glb`: a rig of at least two lights, a
//! second run replacing it, the character brighter in Cycles with the rig beside the lamp,
//! the Cycles render matching `elum render` of the same rig (the cross-check's tolerance),
//! Clear rig removing exactly what was added, a clip keyed over its span with CONSTANT keys
//! at its cuts, a document sent over TCP applied only on APPLY (with the studio's limits and
//! token), a missing `elum` reported with the fix, bad input as one line, the energies
//! Blender's glTF importer gives, the Light size tweak's disk area lights, the alternatives,
//! and Fit my lights. The script prints one line per test
//! and its measurements; this test fails when Blender's exit status says one failed.

use crate::support::{external, root};

#[test]
fn the_addon_lights_a_blender_scene_and_takes_the_live_link() {
    let dir = tempfile::tempdir().unwrap();
    let scripts = dir.path().join("user-scripts");
    let config = dir.path().join("user-config");
    let out = dir.path().join("out");
    for d in [&scripts, &config, &out] {
        std::fs::create_dir_all(d).unwrap();
    }
    let mut cmd =
        external::blender_python(&root().join("integrations/blender/tests/test_addon.py"));
    cmd.arg("--elum")
        .arg(env!("CARGO_BIN_EXE_elum"))
        .arg("--out")
        .arg(&out)
        // The add-on is installed here, and nothing reaches the user's own Blender settings.
        .env("BLENDER_USER_SCRIPTS", &scripts)
        .env("BLENDER_USER_CONFIG", &config);
    let started = std::time::Instant::now();
    let done = external::output(&mut cmd);
    let stdout = String::from_utf8_lossy(&done.stdout);
    let report: Vec<&str> = stdout
        .lines()
        .filter(|l| {
            l.starts_with("ok ")
                || l.starts_with("FAIL ")
                || l.starts_with("  ")
                || l.starts_with("Traceback")
                || (l.contains("Error:") && !l.starts_with("Error:"))
                || l.contains("passed,")
        })
        .collect();
    eprintln!(
        "{}\nblender: {:.1} s in all",
        report.join("\n"),
        started.elapsed().as_secs_f64()
    );
    let summary = stdout
        .lines()
        .rev()
        .find(|l| l.contains(" passed, "))
        .unwrap_or_else(|| {
            let tail: Vec<&str> = stdout.lines().rev().take(40).collect();
            panic!(
                "the add-on's tests did not finish (status {}): {}\n{}",
                done.status,
                tail.into_iter().rev().collect::<Vec<_>>().join("\n"),
                String::from_utf8_lossy(&done.stderr)
            )
        });
    let passed: usize = summary
        .split_whitespace()
        .next()
        .and_then(|n| n.parse().ok())
        .unwrap_or(0);
    assert!(
        done.status.success() && summary.contains(" 0 failed"),
        "the Blender add-on's tests failed: {summary}"
    );
    assert!(passed >= 13, "only {passed} add-on tests ran: {summary}");
}
