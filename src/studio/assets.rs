//! The page and the scripts it loads, embedded in the binary at build time: our page
//! (`src/studio/page/`) and three.js with the add-ons it uses, from npm (`node_modules/three`,
//! pinned in `package-lock.json`). Nothing comes from a CDN: the studio works offline.
//!
//! The add-ons import `three` by name and each other by relative path; the page's import
//! map names `/vendor/three/build/three.module.js` as `three`, and the files keep their
//! npm paths under `/vendor/three/`, so those relative imports resolve as they do on disk.

/// One embedded file: its URL path, MIME type and bytes.
pub struct Asset {
    /// The URL path it is served at (`/`, `/studio.js`, `/vendor/three/…`).
    pub path: &'static str,
    /// The MIME type it is served with.
    pub content_type: &'static str,
    /// The file's text.
    pub body: &'static str,
}

macro_rules! three {
    ($file:literal) => {
        Asset {
            path: concat!("/vendor/three/", $file),
            content_type: "text/javascript; charset=utf-8",
            body: include_str!(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/node_modules/three/",
                $file
            )),
        }
    };
}

macro_rules! page {
    ($url:literal, $file:literal, $type:literal) => {
        Asset {
            path: $url,
            content_type: $type,
            body: include_str!(concat!("page/", $file)),
        }
    };
}

/// Every file the page needs.
pub static ASSETS: &[Asset] = &[
    page!("/", "index.html", "text/html; charset=utf-8"),
    page!("/studio.js", "studio.js", "text/javascript; charset=utf-8"),
    page!("/studio.css", "studio.css", "text/css; charset=utf-8"),
    three!("build/three.module.js"),
    three!("build/three.core.js"),
    three!("examples/jsm/loaders/GLTFLoader.js"),
    three!("examples/jsm/controls/OrbitControls.js"),
    three!("examples/jsm/utils/BufferGeometryUtils.js"),
    three!("examples/jsm/utils/SkeletonUtils.js"),
    Asset {
        path: "/vendor/three/LICENSE",
        content_type: "text/plain; charset=utf-8",
        body: include_str!(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/node_modules/three/LICENSE"
        )),
    },
];

/// The embedded file at `path`, if any.
pub fn find(path: &str) -> Option<&'static Asset> {
    ASSETS.iter().find(|a| a.path == path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_relative_import_of_an_embedded_script_is_embedded() {
        for a in ASSETS.iter().filter(|a| a.path.ends_with(".js")) {
            for line in a.body.lines() {
                let Some(from) = line.split(" from '").nth(1) else {
                    continue;
                };
                let target = from.split('\'').next().unwrap_or("");
                if target == "three" || !target.starts_with('.') {
                    continue;
                }
                let dir = &a.path[..a.path.rfind('/').unwrap()];
                let mut parts: Vec<&str> = dir.split('/').collect();
                for p in target.split('/') {
                    match p {
                        "." => {}
                        ".." => {
                            parts.pop();
                        }
                        p => parts.push(p),
                    }
                }
                let resolved = parts.join("/");
                assert!(find(&resolved).is_some(), "{} imports {resolved}", a.path);
            }
        }
    }

    #[test]
    fn the_page_maps_three_to_the_embedded_build() {
        let page = find("/").unwrap().body;
        assert!(page.contains(r#""three": "/vendor/three/build/three.module.js""#));
        assert!(
            !page.contains("http://") && !page.contains("https://"),
            "no CDN"
        );
    }
}
