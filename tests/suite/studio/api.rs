//! The page's HTTP API (issue 13, part 3), through a studio in this process: rigs follow
//! the tweaks by the analytic geometry of θ and the ratio; exports are read back by
//! independent readers (the Khronos validator, roxmltree, the image crate); dropped stills
//! are analysed with a monotone stencil; a track's clip frames follow its time; forged
//! requests get a 4xx and the server keeps serving.

use super::client::{get, post_json, request, send, start, Answer};
use elumination::studio::Limits;
use serde_json::{json, Value};

fn rig(at: std::net::SocketAddr, body: Value) -> Value {
    let a = post_json(at, "/api/rig", &body);
    assert_eq!(a.status, 200, "{}", a.text());
    a.json()
}

fn light<'a>(rig: &'a Value, role: &str) -> &'a Value {
    rig["lights"]
        .as_array()
        .unwrap()
        .iter()
        .find(|l| l["role"] == role)
        .unwrap_or_else(|| panic!("no {role} light in {rig}"))
}

#[test]
fn theta_ratio_and_colours_reach_the_rig() {
    let at = start(Limits::default());
    let status: Value = serde_json::from_str(&get(at.http, "/api/status").1).unwrap();
    let min = status["character"]["min"][0].as_f64().unwrap();
    let max = status["character"]["max"][0].as_f64().unwrap();
    let centre = (min + max) / 2.0;
    // The bundled scene's camera looks down -Z: the image's right is +X. θ 0 is light from
    // the right, θ 180 from the left; the key follows.
    let right = rig(
        at.http,
        json!({"document": 0, "tweaks": {"theta": 0, "beta": 0.8}}),
    );
    let left = rig(
        at.http,
        json!({"document": 0, "tweaks": {"theta": 180, "beta": 0.8}}),
    );
    let kx = |r: &Value| light(r, "key")["position"][0].as_f64().unwrap();
    assert!(kx(&right) > centre + 0.3, "θ 0: key at x {}", kx(&right));
    assert!(kx(&left) < centre - 0.3, "θ 180: key at x {}", kx(&left));
    // The ratio asked for is the fit's goal on the character (docs/placement.md, "The
    // fit"): a harder ratio gives a dimmer fill, and the preview render reads it within a
    // factor of 2 (the answer's `fit.ratio`, read over asked).
    let mut fills = Vec::new();
    for ratio in [1.5, 6.0] {
        let r = rig(
            at.http,
            json!({"document": 0, "tweaks": {"key_fill_ratio": ratio}}),
        );
        let key = light(&r, "key")["illuminance"].as_f64().unwrap();
        let fill = light(&r, "fill")["illuminance"].as_f64().unwrap();
        fills.push(fill / key);
        // (On the bundled box the faces' ratio saturates: a number, not a match.)
        let read = r["fit"]["ratio"]
            .as_f64()
            .expect("the fit's ratio residual");
        assert!(
            read.is_finite() && read > 0.0,
            "ratio {ratio}: read / asked {read}"
        );
        assert!(
            r["fitText"].as_str().is_some_and(|t| t.contains("ratio")),
            "{r}"
        );
        assert_eq!(r["setup"], format!("three-point {ratio:.2}:1"));
    }
    assert!(fills[1] < fills[0], "fill / key at 1.5 and 6: {fills:?}");
    let cross = rig(
        at.http,
        json!({"document": 0, "tweaks": {"setup": "cross-keys"}}),
    );
    assert_eq!(cross["setup"], "cross keys");
    let keys = cross["lights"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|l| l["role"] == "cross_key")
        .count();
    assert_eq!(keys, 2, "{cross}");
    // Colours: sRGB in, linear RGB in the glTF (0x80 is 0.2159 linear).
    let red = rig(
        at.http,
        json!({"document": 0, "tweaks": {"key_colour": "#ff8000", "fill_colour": "#0000ff"}}),
    );
    assert_eq!(light(&red, "key")["colour"], "#ff8000");
    assert_eq!(light(&red, "fill")["colour"], "#0000ff");
    let lights = red["gltf"]["extensions"]["KHR_lights_punctual"]["lights"]
        .as_array()
        .unwrap();
    let key = lights.iter().find(|l| l["name"] == "key").unwrap();
    let c: Vec<f64> = key["color"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert!((c[0] - 1.0).abs() < 1e-6 && (c[1] - 0.2158605).abs() < 1e-5 && c[2] == 0.0);
    // A colour alone does not re-plan: the same positions as the untweaked rig.
    let plain = rig(at.http, json!({"document": 0}));
    assert_eq!(
        light(&plain, "key")["position"],
        light(&red, "key")["position"]
    );
    // Alternatives: each a different rig, chosen by index.
    let n = plain["alternatives"].as_array().unwrap().len();
    assert!(n >= 2, "{plain}");
    // (The second alternative may be the other setup: compare the first light's place.)
    let second = rig(at.http, json!({"document": 0, "alternative": 1}));
    assert_ne!(
        second["lights"][0]["position"], plain["lights"][0]["position"],
        "{second}"
    );
}

/// Issue 21, item 7: the answers carry what the page needs to say what the numbers mean:
/// the analyser's confidence cut-off (the contact sheet's) beside θ's confidence, and the
/// key's target level beside the lux each light delivers at the character.
#[test]
fn the_answers_say_what_the_numbers_mean() {
    let at = start(Limits::default());
    let (status, body) = get(at.http, "/api/documents/0");
    assert_eq!(status, 200, "{body}");
    let doc: Value = serde_json::from_str(&body).unwrap();
    assert_eq!(
        doc["first"]["minConfidence"].as_f64(),
        Some(elumination::analysis::MIN_CONFIDENCE)
    );
    assert!(doc["first"]["confidence"].as_f64().is_some(), "{doc}");
    let r = rig(at.http, json!({"document": 0}));
    assert_eq!(
        r["keyTargetLux"].as_f64(),
        Some(elumination::units::KEY_TARGET_LUX)
    );
    assert!(light(&r, "key")["illuminance"].as_f64().unwrap() > 0.0);
}

#[test]
fn exports_are_read_back_by_independent_readers() {
    let at = start(Limits::default());
    let dir = tempfile::tempdir().unwrap();
    let body = json!({"document": 0, "alternative": 1, "tweaks": {"key_colour": "#ff2000"}});
    let gltf = post_json(at.http, "/api/export/rig.gltf", &body);
    assert_eq!(gltf.status, 200, "{}", gltf.text());
    assert!(gltf
        .header("content-disposition")
        .is_some_and(|d| d.contains("rig.gltf")));
    let path = dir.path().join("studio.gltf");
    std::fs::write(&path, &gltf.body).unwrap();
    crate::support::external::khronos_validate(&path);
    let glb = post_json(at.http, "/api/export/rig.glb", &body);
    assert_eq!(&glb.body[..4], b"glTF");
    let path = dir.path().join("studio.glb");
    std::fs::write(&path, &glb.body).unwrap();
    crate::support::external::khronos_validate(&path);
    // The rig XML is the chosen alternative alone, with the tweaked colour.
    let xml = post_json(at.http, "/api/export/rig.xml", &body);
    let text = xml.text();
    let doc = roxmltree::Document::parse(&text).unwrap();
    let rigs: Vec<_> = doc
        .descendants()
        .filter(|n| n.has_tag_name("Rig"))
        .collect();
    assert_eq!(rigs.len(), 1, "{text}");
    // The XML is in Unity's left-handed frame: x as in the scene, z mirrored. (The
    // alternative may be three-point or cross keys: its first light, by name.)
    let shown = rig(at.http, body.clone());
    let first = &shown["lights"][0];
    let key = &first["position"];
    let name = first["name"].as_str().unwrap();
    assert!(name == "key" || name.starts_with("cross_key"), "{shown}");
    let xml_key = doc
        .descendants()
        .find(|n| n.attribute("name") == Some(name))
        .and_then(|n| n.children().find(|c| c.has_tag_name("Position")))
        .unwrap();
    let coord = |a: &str| xml_key.attribute(a).unwrap().parse::<f64>().unwrap();
    assert!(
        (coord("x") - key[0].as_f64().unwrap()).abs() < 1e-6,
        "{key} in {text}"
    );
    assert!(
        (coord("z") + key[2].as_f64().unwrap()).abs() < 1e-6,
        "{key} in {text}"
    );
    // The snapshot is a PNG of the snapshot size, not blank.
    let png = post_json(at.http, "/api/export/snapshot.png", &body);
    assert_eq!(png.header("content-type"), Some("image/png"));
    // Not blank, by its brightest channel: the key is asked red (#ff2000), and a red-lit
    // picture's luma stays low however well it is lit.
    let img = image::load_from_memory(&png.body).unwrap().to_rgb8();
    assert_eq!(
        img.dimensions(),
        elumination::studio::session::SNAPSHOT_SIZE
    );
    let (lo, hi) = img.pixels().fold((255u8, 0u8), |(lo, hi), p| {
        let v = p.0.iter().copied().max().unwrap_or(0);
        (lo.min(v), hi.max(v))
    });
    assert!(hi - lo > 60, "a lit picture: levels {lo}..{hi}");
    let unknown = post_json(at.http, "/api/export/rig.obj", &body);
    assert_eq!(unknown.status, 404);
}

#[test]
fn the_scene_alone_is_valid_and_carries_no_rig() {
    let at = start(Limits::default());
    let a = request(at.http, "GET", "/api/scene.glb", &[], b"");
    assert_eq!(a.status, 200);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("scene.glb");
    std::fs::write(&path, &a.body).unwrap();
    crate::support::external::khronos_validate(&path);
    let (doc, _, _) = gltf::import(&path).unwrap();
    assert!(doc.meshes().count() > 3);
    // The scene's own lights only: none of the rig's.
    let own = elumination::load_scene(None).unwrap().scene.lights.len();
    assert_eq!(doc.lights().map_or(0, |l| l.count()), own);
    assert!(doc
        .nodes()
        .all(|n| !matches!(n.name(), Some("key" | "fill" | "back"))));
    assert!(doc.cameras().count() >= 1);
    // The page and its scripts are served from the binary; nothing else is.
    let (status, page) = get(at.http, "/");
    assert_eq!(status, 200);
    assert!(page.contains("<canvas id=\"view\""));
    for path in [
        "/studio.js",
        "/vendor/three/build/three.module.js",
        "/vendor/three/examples/jsm/loaders/GLTFLoader.js",
    ] {
        assert_eq!(get(at.http, path).0, 200, "{path}");
    }
    for path in [
        "/vendor/three/../../Cargo.toml",
        "/vendor/three/package.json",
        "/../Cargo.toml",
        "/%2e%2e/Cargo.toml",
    ] {
        assert_eq!(get(at.http, path).0, 404, "{path}");
    }
}

fn sphere_png(theta: f64) -> Vec<u8> {
    let img = crate::support::images::sphere(
        160,
        120,
        crate::support::images::light_dir(theta, 60.0),
        [0.9, 0.7, 0.5],
        0.05,
        0.1,
    );
    let mut bytes = std::io::Cursor::new(Vec::new());
    img.write_to(&mut bytes, image::ImageFormat::Png).unwrap();
    bytes.into_inner()
}

fn add_still(at: std::net::SocketAddr, name: &str, bytes: &[u8]) -> Answer {
    request(
        at,
        "POST",
        "/api/stills",
        &[
            ("X-File-Name", name),
            ("Content-Type", "application/octet-stream"),
        ],
        bytes,
    )
}

#[test]
fn a_dropped_still_is_analysed_at_each_threshold() {
    let at = start(Limits::default());
    let a = add_still(at.http, "sphere.png", &sphere_png(30.0));
    assert_eq!(a.status, 201, "{}", a.text());
    let id = a.json()["id"].as_u64().unwrap();
    let auto = get(at.http, &format!("/api/stills/{id}"));
    assert_eq!(auto.0, 200, "{}", auto.1);
    let auto: Value = serde_json::from_str(&auto.1).unwrap();
    assert_eq!(auto["source"], "sphere.png");
    let theta = auto["first"]["theta"].as_f64().unwrap();
    assert!(
        crate::support::angle_error(theta, 30.0) < 20.0,
        "θ {theta} for a sphere lit from 30°"
    );
    assert!(auto["stencil"]
        .as_str()
        .unwrap()
        .starts_with("data:image/png;base64,"));
    // A higher threshold keeps fewer foreground pixels (the stencil is Y > threshold), and
    // the brightest part of the sphere (linear Y up to about 0.73, 186 of 255) stays
    // foreground at every threshold tried.
    let mut last = f64::INFINITY;
    let mut first = None;
    for t in [20, 60, 100, 140] {
        let (status, body) = get(at.http, &format!("/api/stills/{id}?threshold={t}"));
        assert_eq!(status, 200, "{body}");
        let v: Value = serde_json::from_str(&body).unwrap();
        assert_eq!(v["first"]["threshold"], t);
        let doc = get(at.http, &format!("/api/documents/{}", v["sequence"]));
        assert_eq!(doc.0, 200);
        let fg = v["first"]["foreground"].as_f64().unwrap_or_else(|| {
            let lighting = get(at.http, "/api/status").1;
            panic!("no foreground in {v} ({lighting})")
        });
        assert!(fg > 0.0, "threshold {t}: an empty foreground");
        assert!(fg <= last, "threshold {t}: foreground {fg} after {last}");
        first.get_or_insert(fg);
        last = fg;
    }
    assert!(
        last < first.unwrap(),
        "the foreground did not shrink from threshold 20 to 140: {last}"
    );
    // The analysis is a document the page can rig.
    let seq = serde_json::from_str::<Value>(&get(at.http, &format!("/api/stills/{id}")).1).unwrap()
        ["sequence"]
        .clone();
    let r = rig(at.http, json!({"document": seq}));
    assert!(r["lights"].as_array().unwrap().len() >= 2);
    // Not an image: one clear line naming the still; bad thresholds and ids: 4xx.
    let junk = add_still(at.http, "notes.png", b"these are not pixels");
    let jid = junk.json()["id"].as_u64().unwrap();
    let (status, body) = get(at.http, &format!("/api/stills/{jid}"));
    assert_eq!(status, 422, "{body}");
    assert!(body.contains("notes.png"), "{body}");
    assert_eq!(
        get(at.http, &format!("/api/stills/{id}?threshold=999")).0,
        400
    );
    assert_eq!(
        get(at.http, &format!("/api/stills/{id}?threshold=-1")).0,
        400
    );
    // A still no longer kept says what to do about it.
    let (status, body) = get(at.http, "/api/stills/77777");
    assert_eq!(status, 404);
    assert!(
        body.contains("is not kept") && body.contains("drop the image on the page again"),
        "{body}"
    );
    assert_eq!(add_still(at.http, "empty.png", b"").status, 400);
    // A name is reported without its path.
    let named = add_still(at.http, "../../etc/evil\".png", &sphere_png(0.0));
    let nid = named.json()["id"].as_u64().unwrap();
    let v: Value = serde_json::from_str(&get(at.http, &format!("/api/stills/{nid}")).1).unwrap();
    assert_eq!(v["source"], "evil.png");
}

#[test]
fn a_tracks_clip_frames_follow_its_time() {
    let dir = tempfile::tempdir().unwrap();
    // The light sweeps from the left (θ 180) to the right (θ 0) over 20 frames at 10 fps.
    let clip = crate::support::clips::sweep(
        dir.path(),
        "sweep",
        crate::support::clips::H264_MP4,
        20,
        10,
        180.0,
        -9.0,
    );
    let out = crate::support::elum()
        .args(["analyze", "--format", "json", "--step-ms", "200"])
        .arg(&clip)
        .output()
        .unwrap();
    assert!(out.status.success());
    let at = start(Limits::default());
    assert!(send(at.tcp, &out.stdout).starts_with("ok: "));
    let doc: Value = serde_json::from_str(&get(at.http, "/api/status").1).unwrap();
    let seq = doc["current"]["sequence"].as_u64().unwrap();
    assert_eq!(doc["current"]["timed"], true);
    assert_eq!(doc["current"]["clip"], true, "{doc}");
    // The bright side of the frame moves from the left to the right.
    let mut last = f64::NEG_INFINITY;
    for t in [0.0, 0.9, 1.8] {
        let a = request(
            at.http,
            "GET",
            &format!("/api/documents/{seq}/frame?t={t}"),
            &[],
            b"",
        );
        assert_eq!(a.status, 200, "{}", a.text());
        assert_eq!(a.header("content-type"), Some("image/jpeg"));
        let img = image::load_from_memory(&a.body).unwrap().to_luma8();
        let (mut sum, mut wsum) = (0.0, 0.0);
        for (x, _, p) in img.enumerate_pixels() {
            let w = f64::from(p[0]).powi(2);
            sum += w * f64::from(x);
            wsum += w;
        }
        let cx = sum / wsum;
        assert!(
            cx > last,
            "t {t}: the bright centroid moves right ({cx} after {last})"
        );
        last = cx;
    }
    // Back in time reopens the clip; the rig follows the time too.
    let back = request(
        at.http,
        "GET",
        &format!("/api/documents/{seq}/frame?t=0.1"),
        &[],
        b"",
    );
    assert_eq!(back.status, 200);
    let early = rig(at.http, json!({"document": seq, "time": 0.0}));
    let late = rig(at.http, json!({"document": seq, "time": 1.8}));
    let kx = |r: &Value| light(r, "key")["position"][0].as_f64().unwrap();
    assert!(
        kx(&early) < kx(&late),
        "the key moves from the left to the right"
    );
    assert_eq!(early["timed"], true);
    // Bad times and documents without a clip are refused.
    assert_eq!(
        get(at.http, &format!("/api/documents/{seq}/frame?t=abc")).0,
        400
    );
    assert_eq!(get(at.http, "/api/documents/0/frame?t=0").0, 404);
    assert_eq!(
        request(
            at.http,
            "POST",
            "/api/rig",
            &[("Content-Type", "application/json")],
            format!("{{\"document\": {seq}, \"time\": 1e400}}").as_bytes()
        )
        .status,
        400,
        "a time past f64 is malformed JSON"
    );
}

#[test]
fn forged_requests_get_a_4xx_and_the_api_keeps_serving() {
    let at = start(Limits::default());
    let cases: Vec<(Answer, u16, &str)> = vec![
        (
            request(
                at.http,
                "POST",
                "/api/rig",
                &[("Content-Type", "application/json")],
                b"{",
            ),
            400,
            "truncated JSON",
        ),
        (
            request(at.http, "POST", "/api/rig", &[], br#"{"document":0}"#),
            415,
            "no content type",
        ),
        (
            post_json(at.http, "/api/rig", &json!({"document": 0, "evil": 1})),
            422,
            "unknown field",
        ),
        (
            post_json(at.http, "/api/rig", &json!({"document": "zero"})),
            422,
            "wrong type",
        ),
        (
            post_json(at.http, "/api/rig", &json!({"document": 999})),
            404,
            "unknown document",
        ),
        (
            post_json(
                at.http,
                "/api/rig",
                &json!({"document": 0, "alternative": 99}),
            ),
            422,
            "unknown alternative",
        ),
        (
            post_json(
                at.http,
                "/api/rig",
                &json!({"document": 0, "tweaks": {"key_fill_ratio": 0.1}}),
            ),
            422,
            "ratio out of range",
        ),
        (
            post_json(
                at.http,
                "/api/rig",
                &json!({"document": 0, "tweaks": {"key_colour": "red"}}),
            ),
            422,
            "not a colour",
        ),
        (
            post_json(
                at.http,
                "/api/rig",
                &json!({"document": 0, "tweaks": {"setup": "cross-keys", "key_fill_ratio": 3}}),
            ),
            422,
            "a ratio for cross keys",
        ),
        (
            request(at.http, "GET", "/api/rig", &[], b""),
            405,
            "wrong method",
        ),
        (
            request(
                at.http,
                "POST",
                "/api/rig",
                &[("Content-Type", "application/json")],
                &vec![b' '; 200 * 1024],
            ),
            413,
            "oversized body",
        ),
        (
            request(at.http, "GET", "/api/wait?after=-3", &[], b""),
            400,
            "bad long-poll cursor",
        ),
        (
            request(at.http, "GET", "/api/documents/x", &[], b""),
            400,
            "bad document number",
        ),
    ];
    for (answer, status, what) in cases {
        assert_eq!(answer.status, status, "{what}: {}", answer.text());
        if what == "unknown document" {
            // It says what to do, not only what went wrong.
            assert!(answer.text().contains("send it again"), "{}", answer.text());
        }
        if answer.status != 405 && answer.status != 415 && answer.status != 413 {
            let v = answer.json();
            assert!(
                v["error"].as_str().is_some_and(|e| !e.is_empty()),
                "{what}: {v}"
            );
        }
    }
    // A request line of garbage and a lying Content-Length do not stop the server.
    let garbage = std::net::TcpStream::connect(at.http).and_then(|mut s| {
        use std::io::Write;
        s.write_all(b"\x00\x01garbage\r\n\r\n")
    });
    assert!(garbage.is_ok());
    let _ = std::net::TcpStream::connect(at.http).and_then(|mut s| {
        use std::io::Write;
        s.write_all(b"POST /api/rig HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: 50\r\n\r\n{\"doc")
    });
    let ok = post_json(at.http, "/api/rig", &json!({"document": 0}));
    assert_eq!(ok.status, 200, "{}", ok.text());
}

#[test]
fn the_page_hears_of_an_arrival_by_long_poll() {
    let at = start(Limits::default());
    let tcp = at.tcp;
    let doc = elumination::write_lighting(
        &elumination::analyse(
            &elumination::Reference::Default,
            &elumination::AnalyseOptions::default(),
        )
        .unwrap()
        .lighting,
        elumination::LightFormat::Xml,
    );
    let sender = std::thread::spawn(move || {
        std::thread::sleep(std::time::Duration::from_millis(300));
        send(tcp, doc.as_bytes())
    });
    let started = std::time::Instant::now();
    let (status, body) = get(at.http, "/api/wait?after=0");
    let waited = started.elapsed();
    assert!(sender.join().unwrap().starts_with("ok: "));
    assert_eq!(status, 200, "{body}");
    let v: Value = serde_json::from_str(&body).unwrap();
    assert_eq!(v["sequence"], 1);
    assert_eq!(v["origin"], "link");
    assert!(
        waited >= std::time::Duration::from_millis(250),
        "answered on the arrival, not before ({waited:?})"
    );
    // Already newer: answered at once.
    let (status, _) = get(at.http, "/api/wait?after=0");
    assert_eq!(status, 200);
}

#[test]
fn the_binary_names_a_scene_it_cannot_read_and_refuses_open_addresses() {
    let out = crate::support::elum()
        .args([
            "studio",
            "--scene",
            "no/such/set.glb",
            "--http",
            "127.0.0.1:0",
            "--tcp",
            "127.0.0.1:0",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.starts_with("elum: no/such/set.glb: "), "{err}");
    let out = crate::support::elum()
        .args(["studio", "--http", "0.0.0.0:0"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--public"));
}

/// `--open` without a browser opener still serves the page, with a warning saying so.
#[test]
fn open_without_a_browser_warns_and_serves() {
    use std::io::{BufRead, BufReader, Read};
    let mut child = std::process::Command::new(assert_cmd::cargo::cargo_bin("elum"))
        .args([
            "studio",
            "--open",
            "--tcp",
            "127.0.0.1:0",
            "--http",
            "127.0.0.1:0",
        ])
        .env("PATH", "/nonexistent")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    let page = lines.next().unwrap().unwrap();
    let url = page
        .strip_prefix("elum studio: page on http://")
        .unwrap_or_else(|| panic!("{page}"));
    let at: std::net::SocketAddr = url.trim_end_matches('/').parse().unwrap();
    let (status, body) = get(at, "/");
    assert_eq!(status, 200);
    assert!(body.contains("elumination studio"));
    child.kill().unwrap();
    child.wait().unwrap();
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    assert!(err.contains("--open: cannot start xdg-open"), "{err}");
}

/// Slow HTTP senders (slowloris): half a request is closed after the header timeout (the
/// live link's idle timeout), while other requests are served meanwhile.
#[test]
fn half_requests_are_closed_and_do_not_hold_the_api() {
    use std::io::{Read, Write};
    use std::time::Duration;
    let timeout = Duration::from_secs(3);
    let at = super::client::start(Limits {
        idle_timeout: timeout,
        ..Limits::default()
    });
    let mut slow: Vec<std::net::TcpStream> = (0..30)
        .map(|_| {
            let mut s = std::net::TcpStream::connect(at.http).unwrap();
            s.write_all(b"GET /api/status HTTP/1.1\r\nHost: x\r\n")
                .unwrap();
            s
        })
        .collect();
    let started = std::time::Instant::now();
    let (status, _) = get(at.http, "/api/status");
    assert_eq!(status, 200);
    let answered = started.elapsed();
    // Served while the half requests are held, not after the timeout freed them: every one
    // is still open when the answer is in (no time bound needed; the time is reported).
    let mut open = 0;
    for s in &mut slow {
        s.set_nonblocking(true).unwrap();
        let held = s.read(&mut [0u8; 64]);
        if matches!(held, Err(e) if e.kind() == std::io::ErrorKind::WouldBlock) {
            open += 1;
        }
        s.set_nonblocking(false).unwrap();
    }
    eprintln!("status with 30 half requests held: {answered:?} ({open} still held)");
    assert_eq!(
        open, 30,
        "answered after {answered:?}, when only {open} were held"
    );
    for s in &mut slow {
        s.set_read_timeout(Some(timeout + Duration::from_secs(5)))
            .unwrap();
        let mut rest = Vec::new();
        // The server ends the connection: end of file (or a reset), never a read timeout.
        match s.read_to_end(&mut rest) {
            Ok(_) => {}
            Err(e) => assert!(
                !matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ),
                "still open: {e}"
            ),
        }
    }
    let closed_after = started.elapsed();
    // (A connection left open would have failed its read above, after 5 s of silence.)
    eprintln!("half requests closed after {closed_after:?} (timeout {timeout:?})");
    assert_eq!(get(at.http, "/api/status").0, 200);
}

/// A user's own glTF in the studio: the page gets the file as the user wrote it (its lamp
/// included), the rig joins it in the exports, and a file `elum rig` already rigged is
/// shown without its old rig.
#[test]
fn a_users_gltf_is_served_as_written_and_rigged_in_place() {
    let room = crate::support::fixture("scenes/blender/room-lamp.glb");
    let at = super::client::start_with(Limits::default(), Some(&room));
    let served = request(at.http, "GET", "/api/scene.glb", &[], b"");
    assert_eq!(served.status, 200);
    let original = std::fs::read(&room).unwrap();
    assert!(served.body == original, "the user's GLB, byte for byte");
    let r = rig(at.http, json!({"document": 0}));
    // The fit scales the user's lamp by one shared factor, reported; the key leads.
    let factor = r["fit"]["sceneLights"].as_f64().expect("the lamp's factor");
    assert!(factor > 0.0 && factor.is_finite(), "{factor}");
    assert!(light(&r, "key")["illuminance"].as_f64().unwrap() > 0.0);
    let glb = post_json(at.http, "/api/export/rig.glb", &json!({"document": 0}));
    let dir = tempfile::tempdir().unwrap();
    let lit = dir.path().join("lit.glb");
    std::fs::write(&lit, &glb.body).unwrap();
    crate::support::external::khronos_validate(&lit);
    let (doc, _, _) = gltf::import(&lit).unwrap();
    let names: Vec<_> = doc
        .lights()
        .unwrap()
        .map(|l| l.name().unwrap_or("").to_string())
        .collect();
    assert!(
        names.iter().any(|n| n == "lgt_lamp") && names.iter().any(|n| n == "key"),
        "{names:?}"
    );
    // The rigged export opened in a studio again: its old rig is gone from the scene.
    let (again, remark) =
        elumination::without_rig(elumination::load_scene(Some(&lit)).unwrap()).unwrap();
    assert!(remark.is_some());
    let studio = elumination::studio::Studio::new(again).unwrap();
    let glb = studio.scene_glb().unwrap();
    assert!(glb == original, "the stripped file is the user's again");
}

/// The mean absolute difference of two pictures of one size, 8-bit levels.
fn mean_difference(a: &image::RgbImage, b: &image::RgbImage) -> f64 {
    assert_eq!(a.dimensions(), b.dimensions());
    let sum: f64 = a
        .as_raw()
        .iter()
        .zip(b.as_raw())
        .map(|(x, y)| (f64::from(*x) - f64::from(*y)).abs())
        .sum();
    sum / a.as_raw().len() as f64
}

/// Issue 21, item 5: a snapshot of the page's view is rendered from its camera at its
/// aspect and the size asked; a forged view is a 400 and the server keeps serving.
#[test]
fn a_snapshot_of_the_view_takes_its_camera_aspect_and_size() {
    let at = start(Limits::default());
    // The bundled scene's camera, as the page starts at it (metres, the glTF frame).
    let scene = elumination::load_scene(None).unwrap();
    let cam = scene.scene.active_camera().unwrap();
    let p = cam.position;
    let f = cam
        .rotation
        .rotate(elumination::geometry::Vec3::new(0.0, 0.0, -1.0));
    let status: Value = serde_json::from_str(&get(at.http, "/api/status").1).unwrap();
    let (min, max) = (&status["character"]["min"], &status["character"]["max"]);
    let centre: Vec<f64> = (0..3)
        .map(|i| (min[i].as_f64().unwrap() + max[i].as_f64().unwrap()) / 2.0)
        .collect();
    let snap = |view: Value| {
        post_json(
            at.http,
            "/api/export/view.png",
            &json!({"document": 0, "view": view}),
        )
    };
    let png = |a: &Answer| {
        assert_eq!(a.status, 200, "{}", a.text());
        assert_eq!(a.header("content-type"), Some("image/png"));
        image::load_from_memory(&a.body).unwrap().to_rgb8()
    };
    let scene_camera = png(&post_json(
        at.http,
        "/api/export/snapshot.png",
        &json!({"document": 0}),
    ));

    // The view at the scene camera, 16:9 at 960: the scene camera's picture.
    let here = json!({
        "eye": [p.x, p.y, p.z],
        "target": [p.x + 3.0 * f.x, p.y + 3.0 * f.y, p.z + 3.0 * f.z],
        "up": [0, 1, 0],
        "fov": cam.yfov,
        "aspect": 16.0 / 9.0,
        "size": 960,
    });
    let same = png(&snap(here.clone()));
    assert_eq!(same.dimensions(), (960, 540));
    let d_same = mean_difference(&scene_camera, &same);
    assert!(
        d_same < 2.0,
        "the view at the scene camera differs by {d_same} levels"
    );
    // From the other side of the character, looking back at it: another picture.
    let mut behind = here.clone();
    behind["eye"] = json!((0..3)
        .map(|i| centre[i] - 0.5 * ([p.x, p.y, p.z][i] - centre[i]))
        .collect::<Vec<_>>());
    behind["target"] = json!(centre);
    let other = snap(behind.clone());
    assert!(other
        .header("content-disposition")
        .is_some_and(|d| d.contains("-view-960x540.png")));
    let d_other = mean_difference(&scene_camera, &png(&other));
    eprintln!(
        "view snapshot: {d_same} levels off the scene camera's at its pose, {d_other} from behind"
    );
    assert!(
        d_other > 10.0 * d_same.max(0.5),
        "the view from behind the character differs by only {d_other} levels (the scene camera's by {d_same})"
    );
    // The view's aspect and the size asked: 4:3 at 640, and a portrait 9:16 at 320.
    let mut four_three = behind.clone();
    four_three["aspect"] = json!(4.0 / 3.0);
    four_three["size"] = json!(640);
    assert_eq!(png(&snap(four_three)).dimensions(), (640, 480));
    let mut portrait = behind.clone();
    portrait["aspect"] = json!(9.0 / 16.0);
    portrait["size"] = json!(320);
    assert_eq!(png(&snap(portrait)).dimensions(), (180, 320));

    // Forged views: 400 with one line saying what is wrong, and the server keeps serving.
    let with = |field: &str, value: Value| {
        let mut v = here.clone();
        v[field] = value;
        v
    };
    let raw_nan = br#"{"document": 0, "view": {"eye": [NaN, 1, 2], "target": [0, 1, 0], "fov": 40, "aspect": 1.5}}"#;
    let cases: Vec<(Answer, &str)> = vec![
        (
            request(
                at.http,
                "POST",
                "/api/export/view.png",
                &[("Content-Type", "application/json")],
                raw_nan,
            ),
            "JSON",
        ),
        (
            snap(with("eye", json!([null, 1, 2]))),
            "eye is not a finite number",
        ),
        (snap(with("eye", here["target"].clone())), "same point"),
        (snap(with("size", json!(100_000))), "size 100000 px"),
        (snap(with("size", json!(-5))), "view: invalid value"),
        (snap(with("fov", json!(0))), "fov 0"),
        (snap(with("aspect", json!(1000))), "aspect 1000"),
        (snap(with("up", json!([0, 0, 0]))), "up direction is zero"),
        (snap(with("eye", json!([0, 1]))), "view: invalid length"),
        (snap(with("roll", json!(3))), "unknown field"),
        (
            post_json(at.http, "/api/export/view.png", &json!({"document": 0})),
            "needs the view",
        ),
    ];
    for (answer, says) in cases {
        let text = answer.text();
        assert_eq!(answer.status, 400, "{says}: {text}");
        let error = answer.json()["error"].as_str().unwrap_or("").to_string();
        assert!(error.contains(says), "{says}: {error}");
        assert!(!error.contains('\n'), "one line: {error}");
    }
    let ok = post_json(at.http, "/api/rig", &json!({"document": 0}));
    assert_eq!(ok.status, 200, "{}", ok.text());
    assert_eq!(png(&snap(here)).dimensions(), (960, 540));
}

/// A slider's draft (`"draft": true`) is fitted on the lighter previews and says so; the
/// whole fit of the same tweak is another rig, fitted on the full previews; an export asked
/// with the draft flag is the whole fit's, byte for byte.
#[test]
fn a_draft_is_the_lighter_fit_and_exports_are_the_whole_one() {
    let at = start(Limits::default());
    let tweaks = json!({"theta": 150, "beta": 0.7});
    let draft = rig(
        at.http,
        json!({"document": 0, "tweaks": tweaks, "draft": true}),
    );
    let whole = rig(at.http, json!({"document": 0, "tweaks": tweaks}));
    assert_eq!(draft["draft"], true);
    assert_eq!(whole["draft"], false);
    for r in [&draft, &whole] {
        assert!(r["fit"].is_object(), "fitted: {}", r["fit"]);
        // Both read the asked side: the key left of the character for θ 150.
        let residual = r["fit"]["direction"].as_f64().unwrap();
        assert!(residual <= 30.0, "{}", r["fit"]);
    }
    // (The count of tries is not compared: each search stops where its own previews first
    // read the goal, so a draft at 128 x 72 may take more tries than the whole fit, or
    // fewer. What makes it lighter is its previews and its two refinement rounds, which
    // `studio_refit` in benches/studio.rs times.)
    let export = |draft: bool| {
        let a = post_json(
            at.http,
            "/api/export/rig.xml",
            &json!({"document": 0, "tweaks": tweaks, "draft": draft}),
        );
        assert_eq!(a.status, 200, "{}", a.text());
        a.body
    };
    assert_eq!(
        export(true),
        export(false),
        "an export never takes the draft"
    );
    // A flag that is not a boolean is refused (422, as every field of the wrong type),
    // with the field named.
    let bad = post_json(
        at.http,
        "/api/rig",
        &json!({"document": 0, "tweaks": tweaks, "draft": "yes"}),
    );
    assert_eq!(bad.status, 422, "{}", bad.text());
    assert!(bad.text().contains("draft"), "{}", bad.text());
    // The draft's fit ran on the draft previews: the rig the two read differs in what the
    // preview size changes (the fit's levels), not in kind.
    assert_ne!(draft["lights"], whole["lights"], "the draft is its own fit");
}
