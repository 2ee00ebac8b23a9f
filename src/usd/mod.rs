//! USD output (`docs/usd.md`): the user's scene and the rig as a USD stage, or a light
//! layer over the user's own USD file; and USD scenes read for lighting.
//!
//! * **Stage from a glTF scene** ([`stage`]): the glTF `elum rig` writes (the user's file
//!   with the rig, self-contained) becomes a layer: `/scene` (the default prim) holds the
//!   node hierarchy as `Xform`s with their matrices, meshes as `Mesh` (points, triangles,
//!   normals, `primvars:st`), materials as `UsdPreviewSurface` networks under
//!   `/scene/Looks` with their textures, cameras and the scene's own lights (UsdLux); the
//!   rig is under `/elumination_rig` (a `Scope`), from the rig document itself
//!   ([`lux`]). Further alternatives are `/elumination_rig_2`, ... (inactive); a track is
//!   time samples (the `track` module).
//! * **Light layer** ([`light_layer`]): the rig alone, over the user's file as a sublayer
//!   (not copied), so that opening the layer composes the user's stage with the lights.
//! * **Encodings** ([`Encoding`]): USDA is written here; USDC is the USDA read by the
//!   `openusd` crate and written by its crate-format writer; USDZ is a package (stored,
//!   64-byte-aligned entries) whose first file is the USDA layer, textures after it.
//! * **Frame and units**: Y up, right-handed, metres (`upAxis = "Y"`,
//!   `metersPerUnit = 1`), glTF's own frame, so points and matrices are copied as they are.
//! * **Reading** ([`read`]): a USD stage (USDA, USDC or USDZ, through `openusd`) as the
//!   internal scene: meshes for the bounds, cameras, lights, characters by name.

pub mod lux;
pub mod read;

mod crate_fix;
mod from_gltf;
mod stage;
mod track;

use crate::rig::{RigContent, RigDocument};
use stage::{f, quote, Layer, Prim};

/// How a USD layer is encoded, after its file's extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Encoding {
    /// `.usda`: text.
    Usda,
    /// `.usdc`: the binary crate format.
    Usdc,
    /// `.usdz`: a package with the layer and its textures.
    Usdz,
}

impl Encoding {
    /// The encoding of a lower-case extension (`usda`, `usdc`, `usdz`; `usd` is USDC, as
    /// USD writes it by default).
    pub fn from_extension(ext: &str) -> Option<Encoding> {
        match ext {
            "usda" => Some(Encoding::Usda),
            "usdc" | "usd" => Some(Encoding::Usdc),
            "usdz" => Some(Encoding::Usdz),
            _ => None,
        }
    }
}

/// What a USD output is: the layer (or package) bytes and, beside a `.usda` or `.usdc`,
/// the texture files it refers to (paths relative to the layer's folder).
#[derive(Debug, Clone, PartialEq)]
pub struct UsdFiles {
    /// The file's bytes.
    pub layer: Vec<u8>,
    /// Files to write beside it: (relative path, bytes). Empty for a package.
    pub assets: Vec<(String, Vec<u8>)>,
}

/// Errors of the USD writers and reader. The Display is the cause only.
#[derive(Debug, thiserror::Error)]
pub enum UsdError {
    /// The glTF to convert could not be read.
    #[error("glTF: {0}")]
    Gltf(String),
    /// The layer could not be encoded (crate format, package).
    #[error("cannot encode the USD layer: {0}")]
    Encode(String),
    /// A USD file that does not read as USD.
    #[error("not a USD stage that can be read: {0}")]
    Malformed(String),
    /// A USD stage that reads but is not a scene to light.
    #[error("{0}")]
    Scene(String),
}

/// The prim holding the rig's lights (the best alternative, or a track).
pub const RIG_SCOPE: &str = "elumination_rig";

/// The stage-wide metadata every layer gets: Y up, metres, the default prim.
fn layer_meta(default_prim: &str, doc: &RigDocument) -> Vec<String> {
    let mut meta = vec![
        format!("defaultPrim = {}", quote(default_prim)),
        format!(
            "doc = {}",
            quote(&format!(
                "elumination rig for {} from {}",
                doc.scene, doc.source
            ))
        ),
        "metersPerUnit = 1".to_string(),
        format!("upAxis = {}", quote("Y")),
    ];
    if let RigContent::Track(t) = &doc.content {
        let rate = track::rate(t);
        let (start, end) = track::range(t, rate);
        meta.push(format!("startTimeCode = {}", f(start)));
        meta.push(format!("endTimeCode = {}", f(end)));
        meta.push(format!("timeCodesPerSecond = {}", f(rate)));
        meta.push(format!("framesPerSecond = {}", f(rate)));
    }
    meta
}

/// The rig's scopes: `/elumination_rig` with the best alternative (or the track's lights,
/// time-sampled), `/elumination_rig_K` (inactive) with alternative K.
fn rig_prims(doc: &RigDocument) -> Vec<Prim> {
    let mut out = Vec::new();
    match &doc.content {
        RigContent::Alternatives(rigs) => {
            for (k, rig) in rigs.iter().enumerate() {
                let name = if k == 0 {
                    RIG_SCOPE.to_string()
                } else {
                    format!("{RIG_SCOPE}_{}", k + 1)
                };
                let mut scope = Prim::def("Scope", &name);
                if k > 0 {
                    scope.meta.push("active = false".into());
                }
                set_setup(&mut scope, &rig.setup);
                scope.set("custom double", "elumination:score", f(rig.score));
                for l in &rig.lights {
                    let p = lux::rig_light_prim(l);
                    let name = Prim::unique(&scope.children, &p.name);
                    scope.children.push(Prim { name, ..p });
                }
                out.push(scope);
            }
        }
        RigContent::Track(t) => {
            let mut scope = Prim::def("Scope", RIG_SCOPE);
            if let Some((_, first)) = t.keys.first() {
                set_setup(&mut scope, &first.setup);
                for l in &first.lights {
                    // A disk where any key gives the light a size (a prim's type holds for
                    // the whole track; its radius and level are sampled).
                    let widest = t
                        .keys
                        .iter()
                        .filter_map(|(_, r)| r.lights.iter().find(|x| x.name == l.name))
                        .max_by(|a, b| a.size.total_cmp(&b.size))
                        .unwrap_or(l);
                    let mut p = lux::rig_light_prim(widest);
                    track::sample(&mut p, t, &l.name);
                    let name = Prim::unique(&scope.children, &p.name);
                    scope.children.push(Prim { name, ..p });
                }
            }
            out.push(scope);
        }
    }
    out
}

/// The rig's setup on its scope: `three_point` (with the key/fill ratio) or `cross_keys`.
fn set_setup(scope: &mut Prim, setup: &crate::protocol::Setup) {
    match setup {
        crate::protocol::Setup::ThreePoint { key_fill_ratio } => {
            scope.set("custom string", "elumination:setup", quote("three_point"));
            scope.set(
                "custom double",
                "elumination:keyFillRatio",
                f(*key_fill_ratio),
            );
        }
        crate::protocol::Setup::CrossKeys => {
            scope.set("custom string", "elumination:setup", quote("cross_keys"));
        }
    }
}

/// The stage of a glTF scene lit by `doc`: `glb` is the binary glTF `elum rig` writes for
/// it (self-contained); `stem` names the layer (the output's file stem), and with it the
/// texture folder `STEM_textures` beside a `.usda` or `.usdc` (`textures` in a package).
/// With `lights_only`, only the rig (no `/scene`).
pub fn stage(
    glb: &[u8],
    doc: &RigDocument,
    stem: &str,
    encoding: Encoding,
    lights_only: bool,
) -> Result<UsdFiles, UsdError> {
    let texture_dir = match encoding {
        Encoding::Usdz => "textures".to_string(),
        _ => format!("{}_textures", stage::identifier(stem, "rig")),
    };
    let mut layer = Layer::default();
    let mut textures = Vec::new();
    if lights_only {
        layer.meta = layer_meta(RIG_SCOPE, doc);
    } else {
        let converted = from_gltf::convert(glb, "/scene", &texture_dir)?;
        let mut root = Prim::def("Xform", "scene");
        root.meta.push(format!("kind = {}", quote("assembly")));
        root.children = converted.children;
        textures = converted.textures;
        layer.meta = layer_meta("scene", doc);
        layer.prims.push(root);
    }
    layer.prims.extend(rig_prims(doc));
    encode(&layer, stem, encoding, textures)
}

/// The light layer over a USD scene: `user_layer` (the asset path of the user's file as
/// the layer sees it, relative to the layer's folder) is its one sublayer, and the rig is
/// added beside the user's prims; the user's file is not copied. The default prim is the
/// user's (`default_prim`), else the rig's scope.
pub fn light_layer(
    user_layer: &str,
    default_prim: Option<&str>,
    doc: &RigDocument,
    stem: &str,
    encoding: Encoding,
) -> Result<UsdFiles, UsdError> {
    let mut layer = Layer {
        meta: layer_meta(default_prim.unwrap_or(RIG_SCOPE), doc),
        prims: rig_prims(doc),
    };
    layer
        .meta
        .push(format!("subLayers = [{}]", stage::asset(user_layer)));
    encode(&layer, stem, encoding, Vec::new())
}

fn encode(
    layer: &Layer,
    stem: &str,
    encoding: Encoding,
    textures: Vec<(String, Vec<u8>)>,
) -> Result<UsdFiles, UsdError> {
    let text = layer.to_usda();
    match encoding {
        Encoding::Usda => Ok(UsdFiles {
            layer: text.into_bytes(),
            assets: textures,
        }),
        Encoding::Usdc => Ok(UsdFiles {
            layer: to_crate(&text)?,
            assets: textures,
        }),
        Encoding::Usdz => {
            let name = format!("{}.usda", stage::identifier(stem, "rig"));
            let mut archive = openusd::usdz::ArchiveWriter::new(std::io::Cursor::new(Vec::new()));
            archive
                .add_layer(&name, text.as_bytes())
                .map_err(|e| UsdError::Encode(e.to_string()))?;
            for (path, bytes) in &textures {
                archive
                    .add_layer(path, bytes)
                    .map_err(|e| UsdError::Encode(e.to_string()))?;
            }
            let out = archive
                .finish()
                .map_err(|e| UsdError::Encode(e.to_string()))?;
            Ok(UsdFiles {
                layer: out.into_inner(),
                assets: Vec::new(),
            })
        }
    }
}

/// USDA text in the crate format: parsed by `openusd` and written by its crate writer.
fn to_crate(text: &str) -> Result<Vec<u8>, UsdError> {
    let data = openusd::usda::parse(text).map_err(|e| UsdError::Encode(e.to_string()))?;
    let mut out = std::io::Cursor::new(Vec::new());
    openusd::usdc::CrateWriter::write(&data, &mut out)
        .map_err(|e| UsdError::Encode(format!("{e:#}")))?;
    crate_fix::retype_children(out.into_inner())
}

/// The lights of `doc`'s best rig in UsdLux's units, by rig light name: for the tests and
/// `docs/usd.md`'s table.
pub fn lux_levels(doc: &RigDocument) -> Vec<(String, lux::LuxLevel)> {
    doc.best()
        .map(|r| {
            r.lights
                .iter()
                .map(|l| {
                    (
                        l.name.clone(),
                        lux::lux_level(
                            l.kind,
                            crate::rig::gltf::rig_light_intensity(l),
                            l.spot_angle,
                            l.size,
                        ),
                    )
                })
                .collect()
        })
        .unwrap_or_default()
}
