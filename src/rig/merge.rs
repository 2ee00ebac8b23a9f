//! The rig written back into the user's own glTF (`docs/rig.md`, "Your scene, kept"), and
//! taken out again.
//!
//! **Adding** ([`merge`]: the user's file and a rig document to a `.gltf` or `.glb`). The
//! rig is added, and every addition is marked with an `extras` key [`MARK`]
//! (`"elumination"`), appended after the user's items of its list:
//!
//! * each rig's lights are appended to `KHR_lights_punctual.lights`, on new nodes under one
//!   group node per rig, named by [`group_name`]: [`GROUP`] (`elumination_rig`) for the
//!   best alternative or a track, `elumination_rig_2`, ... for the others; the group's
//!   `extras` hold the rank, score, setup (and key/fill ratio) and the fit's result;
//! * the best alternative's group (a track's, which holds its first key's lights) joins the
//!   default scene's root nodes; alternatives 2, 3, ... are new glTF scenes appended after
//!   the user's (`NAME (alternative K)`): the default scene's root nodes plus that
//!   alternative's group;
//! * a track's animation (`elumination_light_track`, its cuts in its `extras`) is appended,
//!   with its accessors and buffer views: in a `.gltf` on a new buffer (a `data:` URI)
//!   after the user's; in a `.glb` at the end of the binary chunk (4-byte aligned, after the
//!   user's bytes, which stay as they were), buffer 0's `byteLength` grown to hold them and
//!   the user's length kept in `asset.extras.elumination.userBinByteLength`;
//! * `KHR_lights_punctual` (and `KHR_animation_pointer` for a track) are added to
//!   `extensionsUsed` when missing; `asset.extras.elumination` holds the generator, the
//!   rig's scene and source, the group's name, the exposure hint and the fit's factor on
//!   the scene's lights (left out when the user's `asset.extras` is not an object).
//!
//! The one change to the user's own items: when the fit set a factor on the scene's lights,
//! their `intensity` is scaled by it, and the levels as they were are kept in
//! `asset.extras.elumination.userLightIntensities`.
//!
//! **Resources.** The output is self-contained. A `.glb` input's binary chunk stays the
//! binary chunk of a `.glb` output (byte for byte), or becomes buffer 0's `data:` URI in a
//! `.gltf` output; a `.gltf` input's buffer 0 becomes the binary chunk of a `.glb` output
//! (its `uri` removed). External buffers (relative URIs, resolved against the input's folder
//! and percent-decoded) are embedded as `data:` URIs of their exact bytes; other `data:`
//! buffers are carried over as they are. Images with a URI become `data:` URIs in a
//! `.gltf` output; in a `.glb` output they move into the binary chunk, each on a new buffer
//! view (their `uri` replaced by `bufferView` and `mimeType`). Indices and every other field
//! stay as they were.
//!
//! **Taking out** ([`strip`]). The user's light levels are put back; the marked additions,
//! which follow the user's items in every list (nodes, scenes, animations, accessors,
//! buffer views, buffers, lights), are cut, a list left empty going with them; the rig's
//! groups leave the scenes' roots; the extensions only the rig used leave
//! `extensionsUsed`; buffer 0 and the binary chunk are cut back to the user's length; the
//! asset's mark goes. Resources `merge` embedded stay embedded. The result is a
//! [`Stripped`]: no rig, the file without it, or a file whose marked items are mixed with
//! the user's, left as it is ([`Stripped::Tangled`]).

use super::gltf::{
    base64, exposure_hint, glb, rig_light_def, rig_light_node, track_animation, Builder, Container,
};
use super::{Rig, RigContent, RigDocument, RigError, RigTrack};
use crate::scene::gltf::{BinChunk, GltfFile};
use serde_json::{json, Map, Value};
use std::borrow::Cow;

/// Name of the group node holding the (best) rig's lights.
pub const GROUP: &str = "elumination_rig";

/// The `extras` key that marks every addition.
pub const MARK: &str = "elumination";

/// The user's glTF with `doc`'s rig added, as a file in `container`.
pub fn merge(
    file: &GltfFile,
    doc: &RigDocument,
    container: Container,
) -> Result<Vec<u8>, RigError> {
    let (root, bin) = merge_parts(file, doc, container)?;
    match container {
        Container::Glb => glb(&root, bin.map(Cow::into_owned)),
        Container::Gltf => {
            serde_json::to_vec_pretty(&root).map_err(|e| RigError::Gltf(e.to_string()))
        }
    }
}

/// [`merge`] before the file is written: the JSON document and, for a `.glb`, its binary
/// chunk, which is the user's own (borrowed, not copied) unless the rig's data or the
/// user's images joined it.
pub(crate) fn merge_parts<'a>(
    file: &'a GltfFile,
    doc: &RigDocument,
    container: Container,
) -> Result<(Value, BinChunk<'a>), RigError> {
    let mut root = file.json.clone();
    let user_bin_length = buffer0_length(file.json.get("buffers"));
    let mut bin = embed_resources(&mut root, file, container)?;
    let Some(obj) = root.as_object_mut() else {
        return Err(RigError::Gltf("the glTF JSON is not an object".into()));
    };
    let default_scene = default_scene_index(obj)?;
    let user_roots = scene_nodes(obj, default_scene)?.clone();
    let user_levels = scale_user_lights(obj, doc.scene_light_factor());
    let mut added = Additions::default();
    match &doc.content {
        RigContent::Alternatives(rigs) => {
            add_alternatives(obj, &mut added, default_scene, &user_roots, rigs)?;
        }
        RigContent::Track(track) => {
            add_track(obj, &mut added, default_scene, track, container, &mut bin)?;
        }
    }
    extensions_used(obj, &added)?;
    // Did the rig's data or the user's images join the user's bytes in the binary chunk?
    let grown =
        container == Container::Glb && buffer0_length(obj.get("buffers")) != user_bin_length;
    asset_hint(obj, doc, user_bin_length.filter(|_| grown));
    if let Some(levels) = user_levels {
        keep_user_levels(obj, levels);
    }
    Ok((root, bin))
}

/// Buffer 0's `byteLength` in a `buffers` array.
fn buffer0_length(buffers: Option<&Value>) -> Option<u64> {
    buffers?.get(0)?.get("byteLength")?.as_u64()
}

/// Each alternative's group: the best one under the default scene's roots, the others in
/// scenes of their own.
fn add_alternatives(
    obj: &mut Map<String, Value>,
    added: &mut Additions,
    default_scene: usize,
    user_roots: &[Value],
    rigs: &[Rig],
) -> Result<(), RigError> {
    for (i, rig) in rigs.iter().enumerate() {
        let name = group_name(i + 1);
        let (group, _, _) = add_group(obj, added, &name, rig, i + 1)?;
        if i == 0 {
            scene_nodes(obj, default_scene)?.push(json!(group));
        } else {
            add_alternative_scene(obj, default_scene, user_roots, group, rig, i + 1)?;
        }
    }
    Ok(())
}

/// A track: its first rig's group under the default scene's roots, and its animation with
/// the views, accessors and bytes it needs.
fn add_track(
    obj: &mut Map<String, Value>,
    added: &mut Additions,
    default_scene: usize,
    track: &RigTrack,
    container: Container,
    bin: &mut Option<Cow<[u8]>>,
) -> Result<(), RigError> {
    let first = super::gltf::check_track(track)?;
    let (group, nodes, first_light) = add_group(obj, added, GROUP, first, 1)?;
    scene_nodes(obj, default_scene)?.push(json!(group));
    // A .gltf gets a new buffer (a data: URI); a .glb the end of its binary chunk,
    // the only buffer a GLB holds without a URI.
    let buffer = match container {
        Container::Gltf => array(obj, "buffers")?.len(),
        Container::Glb => 0,
    };
    let mut b = Builder::new(buffer, Some(json!({MARK: "rig"})));
    let animation = track_animation(&mut b, track, &nodes, first_light)?;
    let mut animation = animation.into_json("elumination_light_track");
    animation["extras"] = json!({MARK: {"cuts": track.cuts}});
    b.align();
    let view0 = array(obj, "bufferViews")?.len();
    let accessor0 = array(obj, "accessors")?.len();
    let base = match (container, bin.as_mut()) {
        (Container::Glb, Some(chunk)) => {
            if !chunk.len().is_multiple_of(4) {
                let chunk = chunk.to_mut();
                while !chunk.len().is_multiple_of(4) {
                    chunk.push(0);
                }
            }
            chunk.len()
        }
        _ => 0,
    };
    shift_track_indices(&mut b, &mut animation, base, view0, accessor0);
    array(obj, "bufferViews")?.extend(b.views);
    array(obj, "accessors")?.extend(b.accessors);
    store_track_bytes(obj, container, bin, b.bin)?;
    array(obj, "animations")?.push(animation);
    added.pointer = true;
    Ok(())
}

/// The builder numbers bytes, views and accessors from 0: shift them past the user's (the
/// bytes to `base` in the binary chunk, the views to `view0`, the accessors to `accessor0`).
fn shift_track_indices(
    b: &mut Builder,
    animation: &mut Value,
    base: usize,
    view0: usize,
    accessor0: usize,
) {
    for v in &mut b.views {
        if let Some(offset) = v["byteOffset"].as_u64() {
            v["byteOffset"] = json!(offset as usize + base);
        }
    }
    for v in &mut b.accessors {
        if let Some(view) = v["bufferView"].as_u64() {
            v["bufferView"] = json!(view as usize + view0);
        }
    }
    for s in animation["samplers"].as_array_mut().into_iter().flatten() {
        for key in ["input", "output"] {
            if let Some(a) = s[key].as_u64() {
                s[key] = json!(a as usize + accessor0);
            }
        }
    }
}

/// The track's bytes: at the end of a `.glb`'s binary chunk (or as the chunk, when the file
/// has no buffer), or on a new `data:` buffer of a `.gltf`.
fn store_track_bytes(
    obj: &mut Map<String, Value>,
    container: Container,
    bin: &mut Option<Cow<[u8]>>,
    bytes: Vec<u8>,
) -> Result<(), RigError> {
    match (container, bin.as_mut()) {
        (Container::Glb, Some(chunk)) => {
            let chunk = chunk.to_mut();
            chunk.extend_from_slice(&bytes);
            let length = chunk.len();
            array(obj, "buffers")?[0]["byteLength"] = json!(length);
        }
        (Container::Glb, None) => {
            // No binary chunk: the file has no buffer at all (a GLB output makes
            // buffer 0 its chunk); the rig's data becomes buffer 0.
            let buffers = array(obj, "buffers")?;
            if !buffers.is_empty() {
                return Err(gltf_err("a GLB output with buffers but no binary chunk"));
            }
            buffers.push(json!({"byteLength": bytes.len(), "extras": {MARK: "rig"}}));
            *bin = Some(Cow::Owned(bytes));
        }
        (Container::Gltf, _) => {
            array(obj, "buffers")?.push(json!({
                "byteLength": bytes.len(),
                "uri": format!("data:application/octet-stream;base64,{}", base64(&bytes)),
                "extras": {MARK: "rig"}
            }));
        }
    }
    Ok(())
}

/// The user's light levels before the scaling, in `asset.extras.elumination` (where
/// [`strip`] finds them).
fn keep_user_levels(obj: &mut Map<String, Value>, levels: Vec<Value>) {
    if let Some(hint) = obj
        .get_mut("asset")
        .and_then(|a| a.get_mut("extras"))
        .and_then(|e| e.get_mut(MARK))
    {
        hint["userLightIntensities"] = Value::Array(levels);
    }
}

/// The group name of alternative `rank` (1 = best).
pub fn group_name(rank: usize) -> String {
    if rank <= 1 {
        GROUP.to_string()
    } else {
        format!("{GROUP}_{rank}")
    }
}

#[derive(Default)]
struct Additions {
    lights: bool,
    pointer: bool,
}

fn gltf_err(message: impl Into<String>) -> RigError {
    RigError::Gltf(message.into())
}

/// `obj[key]` as an array, created when missing.
fn array<'a>(obj: &'a mut Map<String, Value>, key: &str) -> Result<&'a mut Vec<Value>, RigError> {
    obj.entry(key.to_string())
        .or_insert_with(|| Value::Array(Vec::new()))
        .as_array_mut()
        .ok_or_else(|| gltf_err(format!("`{key}` is not an array")))
}

fn default_scene_index(obj: &Map<String, Value>) -> Result<usize, RigError> {
    let count = obj
        .get("scenes")
        .and_then(Value::as_array)
        .map_or(0, Vec::len);
    let index = obj.get("scene").and_then(Value::as_u64).unwrap_or(0) as usize;
    if index >= count {
        return Err(gltf_err("the file has no scene to add the rig to"));
    }
    Ok(index)
}

fn scene_nodes(obj: &mut Map<String, Value>, scene: usize) -> Result<&mut Vec<Value>, RigError> {
    let scene = array(obj, "scenes")?
        .get_mut(scene)
        .and_then(Value::as_object_mut)
        .ok_or_else(|| gltf_err("the default scene is not an object"))?;
    array(scene, "nodes")
}

fn setup_extras(rig: &Rig, rank: usize) -> Value {
    let mut e = json!({"rank": rank, "score": rig.score});
    match rig.setup {
        crate::protocol::Setup::ThreePoint { key_fill_ratio } => {
            e["setup"] = json!("ThreePoint");
            e["keyFillRatio"] = json!(key_fill_ratio);
        }
        crate::protocol::Setup::CrossKeys => e["setup"] = json!("CrossKeys"),
    }
    if let Some(f) = &rig.fit {
        e["fit"] = json!(f);
    }
    e
}

/// Append `rig`'s light definitions and nodes, and their group node. Returns the group's
/// node index, the light nodes and the index of the first light definition.
fn add_group(
    obj: &mut Map<String, Value>,
    added: &mut Additions,
    name: &str,
    rig: &Rig,
    rank: usize,
) -> Result<(usize, Vec<usize>, usize), RigError> {
    let defs = rig
        .lights
        .iter()
        .map(|l| {
            let mut def = rig_light_def(l)?;
            def["extras"] = json!({MARK: "rig"});
            Ok(def)
        })
        .collect::<Result<Vec<_>, RigError>>()?;
    let lights = {
        let ext = obj
            .entry("extensions")
            .or_insert_with(|| json!({}))
            .as_object_mut()
            .ok_or_else(|| gltf_err("`extensions` is not an object"))?;
        let khr = ext
            .entry("KHR_lights_punctual")
            .or_insert_with(|| json!({}))
            .as_object_mut()
            .ok_or_else(|| gltf_err("`extensions.KHR_lights_punctual` is not an object"))?;
        array(khr, "lights")?
    };
    let first_light = lights.len();
    lights.extend(defs);
    added.lights = true;
    let nodes = array(obj, "nodes")?;
    let mut light_nodes = Vec::with_capacity(rig.lights.len());
    for (j, l) in rig.lights.iter().enumerate() {
        nodes.push(rig_light_node(
            l,
            first_light + j,
            Some((MARK, json!("rig light"))),
        )?);
        light_nodes.push(nodes.len() - 1);
    }
    nodes.push(json!({
        "name": name,
        "children": light_nodes,
        "extras": {MARK: setup_extras(rig, rank)}
    }));
    Ok((nodes.len() - 1, light_nodes, first_light))
}

/// A new scene for alternative `rank`: the default scene's root nodes (as the user wrote
/// them) and the alternative's group.
fn add_alternative_scene(
    obj: &mut Map<String, Value>,
    default_scene: usize,
    user_roots: &[Value],
    group: usize,
    rig: &Rig,
    rank: usize,
) -> Result<(), RigError> {
    let scenes = array(obj, "scenes")?;
    let mut scene = scenes[default_scene].clone();
    let Some(s) = scene.as_object_mut() else {
        return Err(gltf_err("the default scene is not an object"));
    };
    let mut roots = user_roots.to_vec();
    roots.push(json!(group));
    s.insert("nodes".into(), Value::Array(roots));
    let base = s
        .get("name")
        .and_then(Value::as_str)
        .unwrap_or("Scene")
        .to_string();
    s.insert("name".into(), json!(format!("{base} (alternative {rank})")));
    let mark = json!({"alternative": rank, "rig": setup_extras(rig, rank)});
    match s.get_mut("extras") {
        Some(Value::Object(e)) => {
            e.insert(MARK.into(), mark);
        }
        _ => {
            s.insert("extras".into(), json!({MARK: mark}));
        }
    }
    scenes.push(scene);
    Ok(())
}

fn extensions_used(obj: &mut Map<String, Value>, added: &Additions) -> Result<(), RigError> {
    let mut wanted = Vec::new();
    if added.lights {
        wanted.push("KHR_lights_punctual");
    }
    if added.pointer {
        wanted.push("KHR_animation_pointer");
    }
    if wanted.is_empty() {
        return Ok(());
    }
    let used = array(obj, "extensionsUsed")?;
    for w in wanted {
        if !used.iter().any(|u| u.as_str() == Some(w)) {
            used.push(json!(w));
        }
    }
    Ok(())
}

/// The user's own lights scaled by the fit's shared factor (`None` or 1: left as they
/// are). Returns each one's intensity as it was (`null` where the user wrote none, glTF's
/// default 1), for `asset.extras.elumination.userLightIntensities`, from which
/// [`strip`] restores them; `None` when nothing was scaled (no factor, no lights, or an
/// `asset.extras` that is not an object and could not keep them).
fn scale_user_lights(obj: &mut Map<String, Value>, factor: Option<f64>) -> Option<Vec<Value>> {
    let factor = factor.filter(|f| f.is_finite() && *f >= 0.0 && (*f - 1.0).abs() > 1e-9)?;
    let extras_ok = match obj.get("asset").and_then(|a| a.get("extras")) {
        None | Some(Value::Object(_)) => obj.get("asset").is_some_and(Value::is_object),
        Some(_) => false,
    };
    if !extras_ok {
        return None;
    }
    let lights = obj
        .get_mut("extensions")
        .and_then(|e| e.get_mut("KHR_lights_punctual"))
        .and_then(|k| k.get_mut("lights"))
        .and_then(Value::as_array_mut)?;
    if lights.is_empty() {
        return None;
    }
    let mut before = Vec::with_capacity(lights.len());
    for l in lights.iter_mut() {
        let old = l.get("intensity").cloned().unwrap_or(Value::Null);
        let level = old.as_f64().unwrap_or(1.0);
        if let Some(o) = l.as_object_mut() {
            o.insert("intensity".into(), json!(level * factor));
        }
        before.push(old);
    }
    Some(before)
}

/// Put the user's light levels back as `asset.extras.elumination.userLightIntensities`
/// keeps them.
fn restore_user_lights(obj: &mut Map<String, Value>) {
    let Some(levels) = obj
        .get("asset")
        .and_then(|a| a.get("extras"))
        .and_then(|e| e.get(MARK))
        .and_then(|m| m.get("userLightIntensities"))
        .and_then(Value::as_array)
        .cloned()
    else {
        return;
    };
    let Some(lights) = obj
        .get_mut("extensions")
        .and_then(|e| e.get_mut("KHR_lights_punctual"))
        .and_then(|k| k.get_mut("lights"))
        .and_then(Value::as_array_mut)
    else {
        return;
    };
    for (l, old) in lights.iter_mut().zip(levels) {
        if let Some(o) = l.as_object_mut() {
            if old.is_null() {
                o.shift_remove("intensity");
            } else {
                o.insert("intensity".into(), old);
            }
        }
    }
}

/// `asset.extras.elumination`: the exposure hint, the scene and source of the rig, and the
/// group names. Left out when the user's `asset.extras` is not an object.
fn asset_hint(obj: &mut Map<String, Value>, doc: &RigDocument, user_bin_length: Option<u64>) {
    let mut hint = json!({
        "generator": concat!("elumination ", env!("CARGO_PKG_VERSION")),
        "scene": doc.scene,
        "source": doc.source,
        "rigGroup": GROUP,
        "exposure": exposure_hint(),
    });
    if let Some(f) = doc.scene_light_factor() {
        hint["sceneLights"] = json!({"factor": f});
    }
    if let Some(n) = user_bin_length {
        // The rig's data follows the user's bytes in the GLB binary chunk: buffer 0's
        // byteLength before the rig was added.
        hint["userBinByteLength"] = json!(n);
    }
    let Some(asset) = obj.get_mut("asset").and_then(Value::as_object_mut) else {
        return;
    };
    match asset.get_mut("extras") {
        Some(Value::Object(e)) => {
            e.insert(MARK.into(), hint);
        }
        None => {
            asset.insert("extras".into(), json!({MARK: hint}));
        }
        Some(_) => {}
    }
}

/// Make every buffer and image self-contained (see the module docs). Returns the binary
/// chunk of a `.glb` output.
fn embed_resources<'a>(
    root: &mut Value,
    file: &'a GltfFile,
    container: Container,
) -> Result<Option<Cow<'a, [u8]>>, RigError> {
    let mut chunk = None;
    if let Some(buffers) = root.get_mut("buffers").and_then(Value::as_array_mut) {
        for (i, buffer) in buffers.iter_mut().enumerate() {
            if let Some(bytes) = embed_buffer(i, buffer, file, container)? {
                chunk = Some(bytes);
            }
        }
    }
    let moved_images = embed_images(root, file, container)?;
    if !moved_images.is_empty() {
        let bytes_of_chunk = chunk.take().map(Cow::into_owned).unwrap_or_default();
        chunk = Some(Cow::Owned(move_images_to_chunk(
            root,
            bytes_of_chunk,
            moved_images,
        )?));
    }
    Ok(chunk)
}

/// Buffer `i` made self-contained: an external one embedded as a `data:` URI, or, when it
/// becomes the binary chunk of a `.glb` output, its bytes returned (and its `uri` removed).
fn embed_buffer<'a>(
    i: usize,
    buffer: &mut Value,
    file: &'a GltfFile,
    container: Container,
) -> Result<Option<Cow<'a, [u8]>>, RigError> {
    let length = buffer
        .get("byteLength")
        .and_then(Value::as_u64)
        .ok_or_else(|| gltf_err(format!("buffers[{i}] has no byteLength")))?
        as usize;
    match buffer.get("uri").and_then(Value::as_str) {
        Some(uri) => {
            // A .gltf written as .glb: buffer 0 becomes the binary chunk.
            let to_chunk = i == 0 && container == Container::Glb && file.bin.is_none();
            let bytes = if let Some(data) = uri.strip_prefix("data:") {
                if !to_chunk {
                    return Ok(None); // carried as it is
                }
                decode_data_uri(data)
                    .ok_or_else(|| gltf_err(format!("buffers[{i}]: malformed data: URI")))?
            } else {
                read_resource(file, uri, &format!("buffers[{i}]"))?
            };
            if bytes.len() < length {
                return Err(RigError::Resource {
                    uri: uri.to_string(),
                    message: format!("holds {} bytes, buffers[{i}] needs {length}", bytes.len()),
                });
            }
            if to_chunk {
                if let Some(b) = buffer.as_object_mut() {
                    b.remove("uri");
                }
                return Ok(Some(Cow::Owned(bytes[..length].to_vec())));
            }
            buffer["uri"] = json!(data_uri("application/octet-stream", &bytes[..length]));
            Ok(None)
        }
        None => {
            let bin = file.bin.as_ref().filter(|_| i == 0).ok_or_else(|| {
                gltf_err(format!(
                    "buffers[{i}] has no uri and is not the GLB binary chunk"
                ))
            })?;
            if bin.len() < length {
                return Err(gltf_err(format!(
                    "the GLB binary chunk holds {} bytes, buffers[0] needs {length}",
                    bin.len()
                )));
            }
            match container {
                Container::Glb => Ok(Some(Cow::Borrowed(&bin[..]))),
                Container::Gltf => {
                    buffer["uri"] = json!(data_uri("application/octet-stream", &bin[..length]));
                    Ok(None)
                }
            }
        }
    }
}

/// An image with a URI, to move into a `.glb`'s binary chunk: its index, MIME type and
/// bytes.
type MovedImage = (usize, String, Vec<u8>);

/// The images with URIs made self-contained: in a `.gltf` as `data:` URIs; for a `.glb`
/// returned, to move into the binary chunk.
fn embed_images(
    root: &mut Value,
    file: &GltfFile,
    container: Container,
) -> Result<Vec<MovedImage>, RigError> {
    let mut moved_images = Vec::new();
    let Some(images) = root.get_mut("images").and_then(Value::as_array_mut) else {
        return Ok(moved_images);
    };
    for (i, image) in images.iter_mut().enumerate() {
        let Some(uri) = image.get("uri").and_then(Value::as_str) else {
            continue; // in a buffer view: carried with its buffer
        };
        let bytes = if let Some(data) = uri.strip_prefix("data:") {
            if container == Container::Gltf {
                continue;
            }
            decode_data_uri(data)
                .ok_or_else(|| gltf_err(format!("images[{i}]: malformed data: URI")))?
        } else {
            read_resource(file, uri, &format!("images[{i}]"))?
        };
        let mime = image
            .get("mimeType")
            .and_then(Value::as_str)
            .map(str::to_string)
            .unwrap_or_else(|| sniff_image(&bytes).to_string());
        match container {
            Container::Gltf => image["uri"] = json!(data_uri(&mime, &bytes)),
            Container::Glb => moved_images.push((i, mime, bytes)),
        }
    }
    Ok(moved_images)
}

/// A GLB holds images in its binary chunk (the validator flags URIs in a GLB): each moves
/// there, after `bytes_of_chunk`, on a new buffer view, its `uri` replaced by `bufferView`
/// and `mimeType`. Returns the grown chunk.
fn move_images_to_chunk(
    root: &mut Value,
    mut bytes_of_chunk: Vec<u8>,
    moved_images: Vec<MovedImage>,
) -> Result<Vec<u8>, RigError> {
    let buffers = root
        .as_object_mut()
        .map(|o| array(o, "buffers"))
        .transpose()?
        .ok_or_else(|| gltf_err("the glTF JSON is not an object"))?;
    if buffers.is_empty() {
        buffers.push(json!({"byteLength": 0, "extras": {MARK: "images"}}));
    }
    let mut views = Vec::new();
    let first_view = root
        .get("bufferViews")
        .and_then(Value::as_array)
        .map_or(0, Vec::len);
    for (k, (i, mime, bytes)) in moved_images.into_iter().enumerate() {
        while !bytes_of_chunk.len().is_multiple_of(4) {
            bytes_of_chunk.push(0);
        }
        views.push(json!({
            "buffer": 0, "byteOffset": bytes_of_chunk.len(), "byteLength": bytes.len(),
            "extras": {MARK: "image"}
        }));
        bytes_of_chunk.extend_from_slice(&bytes);
        let image = &mut root["images"][i];
        if let Some(o) = image.as_object_mut() {
            o.remove("uri");
            o.insert("bufferView".into(), json!(first_view + k));
            o.insert("mimeType".into(), json!(mime));
        }
    }
    if let Some(o) = root.as_object_mut() {
        array(o, "bufferViews")?.extend(views);
    }
    root["buffers"][0]["byteLength"] = json!(bytes_of_chunk.len());
    Ok(bytes_of_chunk)
}

/// The bytes of a `data:` URI's part after `data:` (`MIME;base64,DATA`, or percent-encoded
/// `MIME,DATA`).
fn decode_data_uri(rest: &str) -> Option<Vec<u8>> {
    let (head, data) = rest.split_once(',')?;
    if head.ends_with(";base64") {
        base64_decode(data)
    } else {
        percent_decode(data).map(String::into_bytes)
    }
}

/// RFC 4648 base64 (padding optional); `None` on a character outside the alphabet.
fn base64_decode(text: &str) -> Option<Vec<u8>> {
    let value = |c: u8| -> Option<u32> {
        Some(u32::from(match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' => 62,
            b'/' => 63,
            _ => return None,
        }))
    };
    let clean = text.trim_end_matches('=').as_bytes();
    let mut out = Vec::with_capacity(clean.len() * 3 / 4);
    for chunk in clean.chunks(4) {
        if chunk.len() == 1 {
            return None;
        }
        let mut n = 0u32;
        for (i, &c) in chunk.iter().enumerate() {
            n |= value(c)? << (18 - 6 * i);
        }
        out.extend_from_slice(&n.to_be_bytes()[1..chunk.len()]);
    }
    Some(out)
}

fn data_uri(mime: &str, bytes: &[u8]) -> String {
    format!("data:{mime};base64,{}", base64(bytes))
}

/// The MIME type of an image by its magic bytes (glTF's two core types, else a generic
/// one).
fn sniff_image(bytes: &[u8]) -> &'static str {
    if bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
        "image/png"
    } else if bytes.starts_with(&[0xFF, 0xD8, 0xFF]) {
        "image/jpeg"
    } else if bytes.len() >= 12 && &bytes[0..4] == b"RIFF" && &bytes[8..12] == b"WEBP" {
        "image/webp"
    } else {
        "application/octet-stream"
    }
}

/// The bytes of a relative URI, resolved against the input's folder.
fn read_resource(file: &GltfFile, uri: &str, what: &str) -> Result<Vec<u8>, RigError> {
    let fail = |message: String| RigError::Resource {
        uri: uri.to_string(),
        message,
    };
    if uri.contains("://") || uri.starts_with('/') || uri.starts_with('\\') {
        return Err(fail(format!(
            "{what}: only relative URIs and data: URIs can be carried into the output"
        )));
    }
    let relative = percent_decode(uri).ok_or_else(|| fail(format!("{what}: malformed URI")))?;
    let path = match &file.base {
        Some(base) => base.join(&relative),
        None => std::path::PathBuf::from(&relative),
    };
    std::fs::read(&path)
        .map_err(|e| fail(format!("{what}: {}", crate::common::io_cause::io_cause(&e))))
}

/// RFC 3986 percent-decoding of a URI path; `None` when an escape is malformed or the
/// result is not UTF-8.
fn percent_decode(uri: &str) -> Option<String> {
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = std::str::from_utf8(bytes.get(i + 1..i + 3)?).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// What [`strip`] found in a glTF.
#[derive(Debug, Clone)]
pub enum Stripped {
    /// No elumination rig: the file as it is.
    NoRig,
    /// The file as it was before `elum rig` added to it, and how many rig lights went.
    Removed {
        /// The glTF as it was before the rig was added.
        file: GltfFile,
        /// How many rig lights were removed.
        lights: usize,
    },
    /// Marked additions that are not where `elum rig` put them (after the user's items):
    /// the file was edited since, and the rig is left in place.
    Tangled(String),
}

/// The user's glTF without the rig `elum rig` added to it (the reverse of [`merge`], by
/// the documented markers: every addition is marked `extras.elumination` and follows the
/// user's items), so that re-rigging a rigged file replaces its rig rather than lighting
/// the scene a second time. Resources `merge` embedded stay embedded (the same bytes).
pub fn strip(file: &GltfFile) -> Stripped {
    let Some(obj) = file.json.as_object() else {
        return Stripped::NoRig;
    };
    if !is_rigged(obj) {
        return Stripped::NoRig;
    }
    let mut root = file.json.clone();
    let Some(obj) = root.as_object_mut() else {
        return Stripped::NoRig;
    };
    restore_user_lights(obj);
    let kept_nodes = match cut_rig_lists(obj) {
        Ok(n) => n,
        Err(e) => return Stripped::Tangled(e),
    };
    drop_rig_roots(obj, kept_nodes);
    let (lights, lights_left) = match cut_rig_lights(obj) {
        Ok(counts) => counts,
        Err(e) => return Stripped::Tangled(e),
    };
    drop_unused_extensions(obj, lights_left);
    let bin = restore_user_bin(obj, file.bin.clone());
    if let Some(asset) = obj.get_mut("asset").and_then(Value::as_object_mut) {
        if let Some(extras) = asset.get_mut("extras").and_then(Value::as_object_mut) {
            extras.shift_remove(MARK);
            if extras.is_empty() {
                asset.shift_remove("extras");
            }
        }
    }
    Stripped::Removed {
        file: GltfFile {
            json: root,
            bin,
            base: file.base.clone(),
        },
        lights,
    }
}

/// The top-level lists `merge` appends its marked additions to.
const RIG_LISTS: [&str; 6] = [
    "nodes",
    "scenes",
    "animations",
    "accessors",
    "bufferViews",
    "buffers",
];

/// Whether an item is one of `merge`'s additions (marked `extras.elumination`).
fn marked(v: &Value) -> bool {
    v.get("extras").and_then(|e| e.get(MARK)).is_some()
}

/// Whether `merge` added to the document: the asset's mark, or a marked item in one of the
/// lists or among the lights.
fn is_rigged(obj: &Map<String, Value>) -> bool {
    let any_marked = |list: Option<&Value>| {
        list.and_then(Value::as_array)
            .is_some_and(|l| l.iter().any(marked))
    };
    let lights = obj
        .get("extensions")
        .and_then(|e| e.get("KHR_lights_punctual"))
        .and_then(|k| k.get("lights"))
        .cloned();
    obj.get("asset")
        .and_then(|a| a.get("extras"))
        .and_then(|e| e.get(MARK))
        .is_some()
        || RIG_LISTS.iter().any(|k| any_marked(obj.get(*k)))
        || any_marked(lights.as_ref())
}

/// Keep the unmarked prefix of a list, returning how many items went; `Err` when a marked
/// item precedes a user's.
fn cut_marked(list: &mut Vec<Value>, key: &str) -> Result<usize, String> {
    let keep = list.iter().take_while(|v| !marked(v)).count();
    if !list[keep..].iter().all(marked) {
        return Err(format!(
            "its {key} mix elumination's additions with others (edited since it was rigged?)"
        ));
    }
    let removed = list.len() - keep;
    list.truncate(keep);
    Ok(removed)
}

/// The additions cut from each of [`RIG_LISTS`] (a list left empty goes). Returns how many
/// nodes are the user's (`usize::MAX` without a node list).
fn cut_rig_lists(obj: &mut Map<String, Value>) -> Result<usize, String> {
    let mut kept_nodes = usize::MAX;
    for key in RIG_LISTS {
        if let Some(list) = obj.get_mut(key).and_then(Value::as_array_mut) {
            cut_marked(list, key)?;
            if key == "nodes" {
                kept_nodes = list.len();
            }
            if list.is_empty() {
                obj.shift_remove(key);
            }
        }
    }
    Ok(kept_nodes)
}

/// The rig's group left the default scene's roots; no user node refers to a rig node.
fn drop_rig_roots(obj: &mut Map<String, Value>, kept_nodes: usize) {
    for scene in obj
        .get_mut("scenes")
        .and_then(Value::as_array_mut)
        .into_iter()
        .flatten()
    {
        if let Some(roots) = scene.get_mut("nodes").and_then(Value::as_array_mut) {
            roots.retain(|i| i.as_u64().is_some_and(|i| (i as usize) < kept_nodes));
        }
    }
}

/// The rig's lights cut from `KHR_lights_punctual` (the extension going when nothing is
/// left). Returns how many went and how many are left.
fn cut_rig_lights(obj: &mut Map<String, Value>) -> Result<(usize, usize), String> {
    let mut lights = 0;
    let mut lights_left = 0;
    if let Some(ext) = obj.get_mut("extensions").and_then(Value::as_object_mut) {
        if let Some(khr) = ext
            .get_mut("KHR_lights_punctual")
            .and_then(Value::as_object_mut)
        {
            if let Some(list) = khr.get_mut("lights").and_then(Value::as_array_mut) {
                let before = list.len();
                cut_marked(list, "lights")?;
                lights = before - list.len();
                lights_left = list.len();
                if list.is_empty() {
                    khr.shift_remove("lights");
                }
            }
            if khr.is_empty() {
                ext.shift_remove("KHR_lights_punctual");
            }
        }
        if ext.is_empty() {
            obj.shift_remove("extensions");
        }
    }
    Ok((lights, lights_left))
}

/// `extensionsUsed` without the extensions only the rig used.
fn drop_unused_extensions(obj: &mut Map<String, Value>, lights_left: usize) {
    let pointer_left = obj
        .get("animations")
        .is_some_and(|a| a.to_string().contains("KHR_animation_pointer"));
    if let Some(used) = obj.get_mut("extensionsUsed").and_then(Value::as_array_mut) {
        used.retain(|u| {
            (u != "KHR_lights_punctual" || lights_left > 0)
                && (u != "KHR_animation_pointer" || pointer_left)
        });
        if used.is_empty() {
            obj.shift_remove("extensionsUsed");
        }
    }
}

/// The binary chunk and buffer 0 cut back to the user's length, when `merge` grew them.
fn restore_user_bin(obj: &mut Map<String, Value>, mut bin: Option<Vec<u8>>) -> Option<Vec<u8>> {
    let user_bin = obj
        .get("asset")
        .and_then(|a| a.get("extras"))
        .and_then(|e| e.get(MARK))
        .and_then(|m| m.get("userBinByteLength"))
        .and_then(Value::as_u64);
    if let Some(n) = user_bin {
        if let Some(b) = obj
            .get_mut("buffers")
            .and_then(Value::as_array_mut)
            .and_then(|b| b.get_mut(0))
        {
            b["byteLength"] = json!(n);
        }
        if let Some(chunk) = bin.as_mut() {
            chunk.truncate(n as usize);
        }
    }
    bin
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percent_decoding() {
        assert_eq!(percent_decode("a%20b.bin").as_deref(), Some("a b.bin"));
        assert_eq!(percent_decode("t%C3%A9.png").as_deref(), Some("té.png"));
        assert_eq!(percent_decode("plain.bin").as_deref(), Some("plain.bin"));
        assert_eq!(percent_decode("bad%2"), None);
        assert_eq!(percent_decode("bad%zz"), None);
    }

    #[test]
    fn image_types_by_magic() {
        assert_eq!(sniff_image(b"\x89PNG\r\n\x1a\n...."), "image/png");
        assert_eq!(sniff_image(&[0xFF, 0xD8, 0xFF, 0xE0]), "image/jpeg");
        assert_eq!(sniff_image(b"RIFF\0\0\0\0WEBPVP8 "), "image/webp");
        assert_eq!(sniff_image(b"GIF89a"), "application/octet-stream");
    }

    #[test]
    fn base64_round_trips_and_refuses_garbage() {
        for n in 0..20 {
            let data: Vec<u8> = (0..n).map(|i| (i * 37 + 11) as u8).collect();
            assert_eq!(base64_decode(&base64(&data)).as_deref(), Some(&data[..]));
        }
        assert_eq!(base64_decode("Zm9vYg").as_deref(), Some(&b"foob"[..]));
        assert_eq!(base64_decode("Zm9v!"), None);
        assert_eq!(base64_decode("Z"), None);
        assert_eq!(
            decode_data_uri("application/octet-stream;base64,Zm9v").as_deref(),
            Some(&b"foo"[..])
        );
        assert_eq!(
            decode_data_uri("text/plain,a%20b").as_deref(),
            Some(&b"a b"[..])
        );
    }

    #[test]
    fn group_names() {
        assert_eq!(group_name(1), "elumination_rig");
        assert_eq!(group_name(3), "elumination_rig_3");
    }
}
