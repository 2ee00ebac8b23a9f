//! A glTF document (the file `elum rig` writes as `.glb`, self-contained) as USD prims:
//! the node hierarchy as `Xform`s with their matrices, meshes as `Mesh`, materials as
//! `UsdPreviewSurface` networks with their textures, cameras and the scene's own lights.
//! The rig's glTF group nodes (`elumination_rig...`) are left out: the rig is written from
//! the rig document ([`super::lux`]).

use super::lux::scene_light_prim;
use super::stage::{asset, f, f32t, identifier, ints, matrix, quote, strings, tuples, v3f, Prim};
use super::UsdError;
use crate::scene::LightKind;
use gltf::khr_lights_punctual::Kind;

/// What the glTF document gives: the prims under the scene's root and the textures they
/// use (archive-relative path, bytes).
pub(crate) struct Converted {
    pub(crate) children: Vec<Prim>,
    pub(crate) textures: Vec<(String, Vec<u8>)>,
}

/// Vertical film back of the cameras, mm (USD's lens units): 24 mm, a full-frame still's,
/// with the horizontal back from the aspect ratio.
pub(crate) const VERTICAL_APERTURE: f64 = 24.0;

/// Convert `glb` (a binary glTF whose resources are all in its binary chunk) to prims
/// under `root` (the path of the prim the children go under); textures are named under
/// `texture_dir`.
pub(crate) fn convert(glb: &[u8], root: &str, texture_dir: &str) -> Result<Converted, UsdError> {
    let glb = without_animations(glb)?;
    let g = gltf::Gltf::from_slice(&glb).map_err(|e| UsdError::Gltf(e.to_string()))?;
    let blob: &[u8] = g.blob.as_deref().unwrap_or(&[]);
    let doc = &g.document;
    let mut c = Converter {
        blob,
        textures: Vec::new(),
        texture_names: vec![None; doc.textures().count()],
        texture_dir: texture_dir.to_string(),
    };
    let scene = doc.default_scene().or_else(|| doc.scenes().next());
    let mut children: Vec<Prim> = Vec::new();
    if let Some(scene) = scene {
        for node in scene.nodes() {
            if is_rig_group(&node) {
                continue;
            }
            let base = node_name(&node);
            let name = Prim::unique(&children, &base);
            let path = format!("{root}/{name}");
            let p = c.node(&node, &name, &path)?;
            children.push(p);
        }
    }
    let mut looks = Prim::def("Scope", &Prim::unique(&children, "Looks"));
    let looks_path = format!("{root}/{}", looks.name);
    let mut used = false;
    for m in doc.materials() {
        let name = material_name(&m);
        let mat = c.material(&m, &name, &format!("{looks_path}/{name}"))?;
        looks.children.push(mat);
        used = true;
    }
    if used {
        // Bind every mesh to its material now that the Looks path is known.
        for p in &mut children {
            bind(p, &looks_path);
        }
        children.push(looks);
    }
    Ok(Converted {
        children,
        textures: c.textures,
    })
}

/// `glb` without its animations: the rig track's (`KHR_animation_pointer` channels, which
/// the gltf crate does not read) is written from the rig document, and the user's own are
/// not carried into USD.
fn without_animations(glb: &[u8]) -> Result<Vec<u8>, UsdError> {
    let split = gltf::binary::Glb::from_slice(glb).map_err(|e| UsdError::Gltf(e.to_string()))?;
    let mut json: serde_json::Value =
        serde_json::from_slice(&split.json).map_err(|e| UsdError::Gltf(e.to_string()))?;
    let Some(root) = json.as_object_mut() else {
        return Err(UsdError::Gltf("the glTF JSON is not an object".into()));
    };
    if root.remove("animations").is_none() {
        return Ok(glb.to_vec());
    }
    for key in ["extensionsUsed", "extensionsRequired"] {
        if let Some(list) = root.get_mut(key).and_then(|v| v.as_array_mut()) {
            list.retain(|e| e != "KHR_animation_pointer");
        }
    }
    crate::rig::gltf::glb(&json, split.bin.map(std::borrow::Cow::into_owned))
        .map_err(|e| UsdError::Gltf(e.to_string()))
}

/// A root node `elum rig` added (its group of rig lights).
fn is_rig_group(node: &gltf::Node) -> bool {
    let named = node
        .name()
        .is_some_and(|n| n.starts_with(crate::rig::merge::GROUP));
    let marked = node.extras().as_ref().is_some_and(|e| {
        e.get()
            .contains(&format!("\"{}\"", crate::rig::merge::MARK))
    });
    named && marked
}

fn node_name(node: &gltf::Node) -> String {
    identifier(node.name().unwrap_or(""), &format!("node_{}", node.index()))
}

fn material_name(m: &gltf::Material) -> String {
    let fallback = format!("material_{}", m.index().unwrap_or(0));
    // Material names are unique by index: the name and the index.
    format!(
        "{}_{}",
        identifier(m.name().unwrap_or(""), &fallback),
        m.index().unwrap_or(0)
    )
}

/// The material name a primitive is bound to, kept in a placeholder until [`bind`].
const BINDING: &str = "__material__";

fn bind(p: &mut Prim, looks: &str) {
    for (name, target) in &mut p.rels {
        if name == "material:binding" {
            if let Some(rest) = target.strip_prefix(BINDING) {
                *target = format!("{looks}/{rest}");
            }
        }
    }
    for c in &mut p.children {
        bind(c, looks);
    }
}

struct Converter<'a> {
    blob: &'a [u8],
    textures: Vec<(String, Vec<u8>)>,
    /// The archive path of each glTF texture once written.
    texture_names: Vec<Option<String>>,
    texture_dir: String,
}

impl Converter<'_> {
    fn node(&mut self, node: &gltf::Node, name: &str, path: &str) -> Result<Prim, UsdError> {
        let mut p = Prim::def("Xform", name);
        let m = node.transform().matrix();
        let flat: [f32; 16] = std::array::from_fn(|i| m[i / 4][i % 4]);
        let identity = flat
            .iter()
            .enumerate()
            .all(|(i, v)| *v == if i % 5 == 0 { 1.0 } else { 0.0 });
        if !identity {
            p.set("matrix4d", "xformOp:transform", matrix(&flat));
            p.set(
                "uniform token[]",
                "xformOpOrder",
                strings(&["xformOp:transform"]),
            );
        }
        p.set(
            "custom string",
            "elumination:gltfName",
            quote(node.name().unwrap_or("")),
        );
        if let Some(mesh) = node.mesh() {
            let base = identifier(mesh.name().unwrap_or(""), &format!("mesh_{}", mesh.index()));
            for (k, prim) in mesh.primitives().enumerate() {
                if prim.mode() != gltf::mesh::Mode::Triangles {
                    continue;
                }
                let wanted = if k == 0 {
                    base.clone()
                } else {
                    format!("{base}_{k}")
                };
                let mname = Prim::unique(&p.children, &wanted);
                let mp = self.mesh(&prim, &mname)?;
                p.children.push(mp);
            }
        }
        if let Some(cam) = node.camera() {
            let cname = Prim::unique(&p.children, &identifier(cam.name().unwrap_or(""), "camera"));
            p.children.push(camera(&cam, &cname));
        }
        if let Some(light) = node.light() {
            let lname = Prim::unique(
                &p.children,
                &identifier(light.name().unwrap_or(""), "light"),
            );
            let (kind, outer, inner) = match light.kind() {
                Kind::Directional => (LightKind::Directional, None, None),
                Kind::Point => (LightKind::Point, None, None),
                Kind::Spot {
                    inner_cone_angle,
                    outer_cone_angle,
                } => (
                    LightKind::Spot,
                    Some(f64::from(outer_cone_angle)),
                    Some(f64::from(inner_cone_angle)),
                ),
            };
            let c = light.color().map(f64::from);
            p.children.push(scene_light_prim(
                &lname,
                kind,
                f64::from(light.intensity()),
                c,
                outer,
                inner,
            ));
        }
        for child in node.children() {
            let cname = Prim::unique(&p.children, &node_name(&child));
            let cpath = format!("{path}/{cname}");
            let cp = self.node(&child, &cname, &cpath)?;
            p.children.push(cp);
        }
        Ok(p)
    }

    fn mesh(&mut self, prim: &gltf::Primitive, name: &str) -> Result<Prim, UsdError> {
        let blob = self.blob;
        let reader = prim.reader(|_| Some(blob));
        let positions: Vec<[f32; 3]> = reader
            .read_positions()
            .ok_or_else(|| UsdError::Gltf(format!("mesh '{name}': a primitive has no POSITION")))?
            .collect();
        let indices: Vec<u32> = match reader.read_indices() {
            Some(ix) => ix.into_u32().collect(),
            None => (0..positions.len() as u32).collect(),
        };
        if let Some(bad) = indices.iter().find(|&&i| i as usize >= positions.len()) {
            return Err(UsdError::Gltf(format!(
                "mesh '{name}': index {bad} is past its {} vertices",
                positions.len()
            )));
        }
        let indices = &indices[..indices.len() / 3 * 3];
        let mut p = Prim::def("Mesh", name);
        let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
        for v in &positions {
            for k in 0..3 {
                lo[k] = lo[k].min(v[k]);
                hi[k] = hi[k].max(v[k]);
            }
        }
        if positions.is_empty() {
            (lo, hi) = ([0.0; 3], [0.0; 3]);
        }
        p.set("float3[]", "extent", tuples(&[lo, hi]));
        p.set(
            "int[]",
            "faceVertexCounts",
            ints(&vec![3; indices.len() / 3]),
        );
        p.set("int[]", "faceVertexIndices", ints(indices));
        p.set("point3f[]", "points", tuples(&positions));
        if let Some(n) = reader.read_normals() {
            let n: Vec<[f32; 3]> = n.collect();
            p.set("normal3f[]", "normals", tuples(&n))
                .with_meta("interpolation", "\"vertex\"");
        }
        if let Some(uv) = reader.read_tex_coords(0) {
            // glTF's v runs down the image, USD's st up it.
            let st: Vec<[f32; 2]> = uv.into_f32().map(|[u, v]| [u, 1.0 - v]).collect();
            p.set("texCoord2f[]", "primvars:st", tuples(&st))
                .with_meta("interpolation", "\"vertex\"");
        }
        p.set("uniform token", "subdivisionScheme", quote("none"));
        let m = prim.material();
        p.set(
            "uniform bool",
            "doubleSided",
            if m.double_sided() { "1" } else { "0" },
        );
        if m.index().is_some() {
            p.meta.push(format!(
                "prepend apiSchemas = {}",
                strings(&["MaterialBindingAPI"])
            ));
            p.rels.push((
                "material:binding".into(),
                format!("{BINDING}{}", material_name(&m)),
            ));
        }
        Ok(p)
    }

    /// The archive path of texture `t`'s image, writing it on first use (`None`: an image
    /// whose bytes are not in the file, or of a type USD does not read).
    fn texture(&mut self, t: &gltf::Texture) -> Option<String> {
        if let Some(Some(done)) = self.texture_names.get(t.index()) {
            return Some(done.clone());
        }
        let image = t.source();
        let (bytes, mime) = match image.source() {
            gltf::image::Source::View { view, mime_type } => {
                let start = view.offset();
                let end = start.checked_add(view.length())?;
                (self.blob.get(start..end)?.to_vec(), mime_type.to_string())
            }
            gltf::image::Source::Uri { .. } => return None,
        };
        let ext = match mime.as_str() {
            "image/png" => "png",
            "image/jpeg" => "jpg",
            _ => return None,
        };
        let name = format!(
            "{}/{}_{}.{ext}",
            self.texture_dir,
            identifier(image.name().unwrap_or(""), "image"),
            image.index()
        );
        self.textures.push((name.clone(), bytes));
        if let Some(slot) = self.texture_names.get_mut(t.index()) {
            *slot = Some(name.clone());
        }
        Some(name)
    }

    fn material(&mut self, m: &gltf::Material, name: &str, path: &str) -> Result<Prim, UsdError> {
        let mut mat = Prim::def("Material", name);
        let pbr = m.pbr_metallic_roughness();
        let mut surface = Prim::def("Shader", "surface");
        surface.set("uniform token", "info:id", quote("UsdPreviewSurface"));
        let base = pbr.base_color_factor().map(f64::from);
        let surface_path = format!("{path}/surface");
        mat.connect(
            "token",
            "outputs:surface",
            &format!("{surface_path}.outputs:surface"),
        );
        let mut shaders: Vec<Prim> = Vec::new();
        let mut st_reader = false;
        let uses_alpha = m.alpha_mode() != gltf::material::AlphaMode::Opaque;
        // Base colour (sRGB), opacity from its alpha when blended or masked.
        match pbr.base_color_texture().and_then(|t| {
            self.texture(&t.texture())
                .map(|file| (file, t.texture().sampler()))
        }) {
            Some((file, sampler)) => {
                let tex = uv_texture(
                    "baseColor",
                    &file,
                    &sampler,
                    "sRGB",
                    [base[0], base[1], base[2], base[3]],
                    [0.0; 4],
                    path,
                );
                surface.connect(
                    "color3f",
                    "inputs:diffuseColor",
                    &format!("{path}/baseColor.outputs:rgb"),
                );
                if uses_alpha {
                    surface.connect(
                        "float",
                        "inputs:opacity",
                        &format!("{path}/baseColor.outputs:a"),
                    );
                }
                shaders.push(tex);
                st_reader = true;
            }
            None => {
                surface.set(
                    "color3f",
                    "inputs:diffuseColor",
                    v3f([base[0], base[1], base[2]]),
                );
                if uses_alpha {
                    surface.set("float", "inputs:opacity", f32t(base[3]));
                }
            }
        }
        if let gltf::material::AlphaMode::Mask = m.alpha_mode() {
            surface.set(
                "float",
                "inputs:opacityThreshold",
                f32t(f64::from(m.alpha_cutoff().unwrap_or(0.5))),
            );
        }
        let (metal, rough) = (
            f64::from(pbr.metallic_factor()),
            f64::from(pbr.roughness_factor()),
        );
        match pbr.metallic_roughness_texture().and_then(|t| {
            self.texture(&t.texture())
                .map(|file| (file, t.texture().sampler()))
        }) {
            Some((file, sampler)) => {
                // glTF: roughness in G, metalness in B.
                shaders.push(uv_texture(
                    "metallicRoughness",
                    &file,
                    &sampler,
                    "raw",
                    [1.0, rough, metal, 1.0],
                    [0.0; 4],
                    path,
                ));
                surface.connect(
                    "float",
                    "inputs:roughness",
                    &format!("{path}/metallicRoughness.outputs:g"),
                );
                surface.connect(
                    "float",
                    "inputs:metallic",
                    &format!("{path}/metallicRoughness.outputs:b"),
                );
                st_reader = true;
            }
            None => {
                surface.set("float", "inputs:metallic", f32t(metal));
                surface.set("float", "inputs:roughness", f32t(rough));
            }
        }
        if let Some((file, sampler, scale)) = m.normal_texture().and_then(|t| {
            self.texture(&t.texture())
                .map(|file| (file, t.texture().sampler(), f64::from(t.scale())))
        }) {
            shaders.push(uv_texture(
                "normal",
                &file,
                &sampler,
                "raw",
                [2.0 * scale, 2.0 * scale, 2.0, 1.0],
                [-scale, -scale, -1.0, 0.0],
                path,
            ));
            surface.connect(
                "normal3f",
                "inputs:normal",
                &format!("{path}/normal.outputs:rgb"),
            );
            st_reader = true;
        }
        if let Some((file, sampler)) = m.occlusion_texture().and_then(|t| {
            self.texture(&t.texture())
                .map(|file| (file, t.texture().sampler()))
        }) {
            shaders.push(uv_texture(
                "occlusion",
                &file,
                &sampler,
                "raw",
                [1.0; 4],
                [0.0; 4],
                path,
            ));
            surface.connect(
                "float",
                "inputs:occlusion",
                &format!("{path}/occlusion.outputs:r"),
            );
            st_reader = true;
        }
        let e = m.emissive_factor().map(f64::from);
        match m.emissive_texture().and_then(|t| {
            self.texture(&t.texture())
                .map(|file| (file, t.texture().sampler()))
        }) {
            Some((file, sampler)) => {
                shaders.push(uv_texture(
                    "emissive",
                    &file,
                    &sampler,
                    "sRGB",
                    [e[0], e[1], e[2], 1.0],
                    [0.0; 4],
                    path,
                ));
                surface.connect(
                    "color3f",
                    "inputs:emissiveColor",
                    &format!("{path}/emissive.outputs:rgb"),
                );
                st_reader = true;
            }
            None if e.iter().any(|v| *v > 0.0) => {
                surface.set("color3f", "inputs:emissiveColor", v3f(e));
            }
            None => {}
        }
        surface.declare("token", "outputs:surface");
        mat.children.push(surface);
        if st_reader {
            let mut reader = Prim::def("Shader", "st");
            reader.set("uniform token", "info:id", quote("UsdPrimvarReader_float2"));
            reader.set("string", "inputs:varname", quote("st"));
            reader.declare("float2", "outputs:result");
            mat.children.push(reader);
        }
        mat.children.extend(shaders);
        Ok(mat)
    }
}

/// A `UsdUVTexture` shader named `name` in the material at `material`, reading `file`
/// through the material's `st` reader, its samples × `scale` + `bias`.
fn uv_texture(
    name: &str,
    file: &str,
    sampler: &gltf::texture::Sampler,
    colour_space: &str,
    scale: [f64; 4],
    bias: [f64; 4],
    material: &str,
) -> Prim {
    use gltf::texture::WrappingMode;
    let wrap = |w: WrappingMode| match w {
        WrappingMode::ClampToEdge => "clamp",
        WrappingMode::MirroredRepeat => "mirror",
        WrappingMode::Repeat => "repeat",
    };
    let mut t = Prim::def("Shader", name);
    t.set("uniform token", "info:id", quote("UsdUVTexture"));
    t.set("asset", "inputs:file", asset(&format!("./{file}")));
    t.connect(
        "float2",
        "inputs:st",
        &format!("{material}/st.outputs:result"),
    );
    t.set("token", "inputs:wrapS", quote(wrap(sampler.wrap_s())));
    t.set("token", "inputs:wrapT", quote(wrap(sampler.wrap_t())));
    t.set("token", "inputs:sourceColorSpace", quote(colour_space));
    let four = |v: [f64; 4]| {
        format!(
            "({}, {}, {}, {})",
            f32t(v[0]),
            f32t(v[1]),
            f32t(v[2]),
            f32t(v[3])
        )
    };
    if scale != [1.0; 4] {
        t.set("float4", "inputs:scale", four(scale));
    }
    if bias != [0.0; 4] {
        t.set("float4", "inputs:bias", four(bias));
    }
    for (ty, out) in [
        ("float3", "rgb"),
        ("float", "r"),
        ("float", "g"),
        ("float", "b"),
        ("float", "a"),
    ] {
        t.declare(ty, &format!("outputs:{out}"));
    }
    t
}

/// A glTF camera as a `Camera` prim (the node's transform is its parent's; both look down
/// -Z with +Y up). Perspective: `focalLength = (verticalAperture / 2) / tan(yfov / 2)`
/// with [`VERTICAL_APERTURE`] and the horizontal back from the aspect ratio (1.5 when the
/// glTF gives none), so the field of view is glTF's. Orthographic: the apertures span
/// `2 × xmag` and `2 × ymag` in tenths of a scene unit (USD's convention).
fn camera(cam: &gltf::Camera, name: &str) -> Prim {
    let mut p = Prim::def("Camera", name);
    match cam.projection() {
        gltf::camera::Projection::Perspective(persp) => {
            let aspect = f64::from(persp.aspect_ratio().unwrap_or(1.5));
            let yfov = f64::from(persp.yfov());
            let focal = (VERTICAL_APERTURE / 2.0) / (yfov / 2.0).tan();
            p.set("token", "projection", quote("perspective"));
            p.set("float", "focalLength", f32t(focal));
            p.set("float", "verticalAperture", f32t(VERTICAL_APERTURE));
            p.set(
                "float",
                "horizontalAperture",
                f32t(VERTICAL_APERTURE * aspect),
            );
            let near = f64::from(persp.znear());
            let far = persp.zfar().map_or(1e6, f64::from);
            p.set(
                "float2",
                "clippingRange",
                format!("({}, {})", f32t(near), f32t(far)),
            );
            p.set("custom double", "elumination:yfov", f(yfov));
        }
        gltf::camera::Projection::Orthographic(o) => {
            p.set("token", "projection", quote("orthographic"));
            p.set(
                "float",
                "horizontalAperture",
                f32t(20.0 * f64::from(o.xmag())),
            );
            p.set(
                "float",
                "verticalAperture",
                f32t(20.0 * f64::from(o.ymag())),
            );
            p.set(
                "float2",
                "clippingRange",
                format!(
                    "({}, {})",
                    f32t(f64::from(o.znear())),
                    f32t(f64::from(o.zfar()))
                ),
            );
        }
    }
    p
}
