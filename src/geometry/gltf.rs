//! glTF 2.0 import and export of container meshes.
//!
//! [`import`] reads a `.gltf` (JSON with external or base64 `data:` buffers) or `.glb` (binary)
//! asset into a world-frame [`Mesh`]: metres, right-handed, z up. Every byte of the input is
//! distrusted: accessors are bounds-checked against their buffer views and buffers, buffer URIs
//! must stay inside the asset's folder, and every problem becomes a [`GltfError`] naming the file,
//! never a panic.
//!
//! [`export_glb`] writes a mesh as a `.glb` with one primitive (and one material) per [`Label`], so
//! that importing it again restores the labels exactly.

use std::borrow::Cow;
use std::fs;
use std::io;
use std::path::{Component, Path, PathBuf};

use base64::engine::{DecodePaddingMode, GeneralPurpose, GeneralPurposeConfig};
use base64::Engine as _;
use glam::{Mat3, Mat4, Vec3};
use gltf::accessor::{DataType, Dimensions};
use gltf::buffer::Source;
use gltf::json::validation::{Checked, Error as ValidationError, Validate};
use gltf::mesh::Mode;
use gltf::Semantic;
use serde_json::{json, Value};

use super::mesh::{Label, Mesh};

/// Which model axis points up in the source asset.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ModelUp {
    /// y up, as the glTF specification requires: model (x, y, z) becomes world (x, −z, y).
    Y,
    /// z up, already the world convention: coordinates are kept.
    Z,
}

/// How [`import`] interprets and limits an asset.
#[derive(Clone, Debug)]
pub struct ImportOptions {
    /// Metres per model unit (1 for metres, 0.001 for millimetres); finite and > 0.
    pub scale_m_per_unit: f32,
    /// Up axis of the model frame.
    pub up: ModelUp,
    /// Move the mesh so its bounding box is centred on x = y = 0 and its lowest point is at z = 0.
    pub center: bool,
    /// Largest accepted size, bytes, of the asset file and of each external buffer file.
    pub max_file_bytes: u64,
    /// Largest accepted number of triangles in the whole scene.
    pub max_triangles: usize,
    /// Largest accepted number of triangles meeting at one point (a fan, such as the bottom of
    /// a many-segment lathe cup): see [`MAX_FAN_TRIANGLES`].
    pub max_fan_triangles: usize,
}

/// Default [`ImportOptions::max_fan_triangles`]: twice the procedural lathe's largest segment
/// count (4096). A fan of n slivers has n bounding boxes that overlap over most of its disc, so
/// obvhs' BVH build over it grows like n² (measured in the test profile: 12 000 slivers 0.5 s,
/// 24 000 slivers 2.0 s; a 50 000-segment cup's two bottom fans and its liquid surface took most
/// of 52 s) and every ray through the disc tests O(n) triangles; 8192 costs about 0.2 s.
pub const MAX_FAN_TRIANGLES: usize = 8192;

impl Default for ImportOptions {
    fn default() -> Self {
        ImportOptions {
            scale_m_per_unit: 1.0,
            up: ModelUp::Y,
            center: true,
            max_file_bytes: 256 << 20,
            max_triangles: 4_000_000,
            max_fan_triangles: MAX_FAN_TRIANGLES,
        }
    }
}

/// A glTF asset that could not be imported: the file and what is wrong with it.
#[derive(Debug, thiserror::Error)]
#[error("{}: {message}", file.display())]
pub struct GltfError {
    /// The asset file given to [`import`].
    pub file: PathBuf,
    /// What is wrong, e.g. "mesh 0 primitive 1: POSITION accessor 3 runs past the end of buffer view 2".
    pub message: String,
}

/// Internal result: the error is the message of a [`GltfError`].
type Res<T> = Result<T, String>;

/// Container labels that glTF material, mesh or node names may carry.
const NAMED_LABELS: [Label; 4] = [
    Label::OuterWall,
    Label::InnerWall,
    Label::InnerBottom,
    Label::Rim,
];

/// glTF component type codes and buffer view targets used by the exporter.
const GL_FLOAT: u32 = 5126;
const GL_UNSIGNED_INT: u32 = 5125;
const GL_ARRAY_BUFFER: u32 = 34962;
const GL_ELEMENT_ARRAY_BUFFER: u32 = 34963;

/// Imports a `.gltf` or `.glb` container as a world-frame mesh (metres, z up).
///
/// The node hierarchy of the default scene (else scene 0, else every root node) is applied, then
/// the up-axis conversion, then `scale_m_per_unit`, then optional centring. A primitive whose
/// material, mesh or node name (checked in that order) is `outer_wall`, `inner_wall`,
/// `inner_bottom` or `rim` gets that label; other triangles are classified geometrically (see
/// `classify` in this module's source). Normals come from the `NORMAL` attribute, normalised, or
/// are area-weighted face normals where it is absent.
pub fn import(path: &Path, opts: &ImportOptions) -> Result<Mesh, GltfError> {
    import_inner(path, opts).map_err(|message| GltfError {
        file: path.to_path_buf(),
        message,
    })
}

/// [`import`] with a plain message as error.
fn import_inner(path: &Path, opts: &ImportOptions) -> Res<Mesh> {
    check_options(opts)?;
    let bytes = read_limited(path, opts.max_file_bytes, "the file")?;
    let (json, bin) = split_container(&bytes)?;
    let (doc, names) = parse_document(json)?;
    let parts = plan_parts(&doc, &names)?;
    check_counts(&parts, opts.max_triangles)?;
    let dir = asset_dir(path);
    let buffers = load_buffers(&doc, &parts, bin, &dir, opts.max_file_bytes)?;
    let mut asm = Assembly::default();
    for part in &parts {
        read_part(part, &buffers, opts.up, &mut asm).map_err(|e| format!("{}: {e}", part.ctx))?;
    }
    let (mesh, flipped) = finish(asm, opts)?;
    if let Some(volume) = flipped {
        eprintln!(
            "notice: {}: the container is inside out (clockwise triangles: signed volume {volume:.3e} m³ < 0); its winding was flipped so that the normals point out of the solid",
            path.display()
        );
    }
    Ok(mesh)
}

/// Refuses options that cannot give a valid mesh.
fn check_options(opts: &ImportOptions) -> Res<()> {
    let s = opts.scale_m_per_unit;
    if !(s.is_finite() && s > 0.0) {
        return Err(format!("scale_m_per_unit must be finite and > 0, got {s}"));
    }
    Ok(())
}

/// Folder that relative buffer URIs are resolved against.
fn asset_dir(path: &Path) -> PathBuf {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// [`crate::input::read_limited`] with glTF messages: `what` names the file, `max` is the
/// `max_file_bytes` limit.
fn read_limited(path: &Path, max: u64, what: &str) -> Res<Vec<u8>> {
    use crate::input::ReadError;
    crate::input::read_limited(path, max).map_err(|e| match e {
        ReadError::TooLarge { .. } => match fs::metadata(path) {
            Ok(m) if m.is_file() && m.len() > max => {
                format!(
                    "{what} is {} bytes, more than max_file_bytes = {max}",
                    m.len()
                )
            }
            _ => format!("{what} grew past max_file_bytes = {max} while being read"),
        },
        ReadError::Io(e) => format!("cannot read {what}: {e}"),
        e => format!("{what}: {e}"),
    })
}

/// Splits the file into its JSON text and the GLB BIN chunk, by content (the GLB magic).
fn split_container(bytes: &[u8]) -> Res<(&[u8], Option<&[u8]>)> {
    if bytes.starts_with(b"glTF") {
        parse_glb(bytes)
    } else if bytes.is_empty() {
        Err("the file is empty".into())
    } else {
        Ok((bytes, None))
    }
}

/// Little-endian u32 at byte `at`, if the bytes are there.
fn le_u32(bytes: &[u8], at: usize) -> Option<u32> {
    let b: [u8; 4] = bytes.get(at..at.checked_add(4)?)?.try_into().ok()?;
    Some(u32::from_le_bytes(b))
}

/// Parses a GLB container: 12-byte header, then chunks; returns (JSON chunk, first BIN chunk).
fn parse_glb(bytes: &[u8]) -> Res<(&[u8], Option<&[u8]>)> {
    let version = le_u32(bytes, 4).ok_or("the GLB header is truncated")?;
    let length = le_u32(bytes, 8).ok_or("the GLB header is truncated")? as usize;
    if version != 2 {
        return Err(format!("GLB version {version} is not supported (only 2)"));
    }
    if length > bytes.len() || length < 20 {
        return Err(format!(
            "the GLB header declares {length} bytes but the file has {} (truncated or corrupt)",
            bytes.len()
        ));
    }
    let chunks = glb_chunks(bytes.get(12..length).unwrap_or_default())?;
    match chunks.first() {
        Some(([b'J', b'S', b'O', b'N'], json)) => {
            let bin = chunks.iter().find(|(k, _)| k == b"BIN\0").map(|(_, d)| *d);
            Ok((json, bin))
        }
        _ => Err("the first GLB chunk is not JSON".into()),
    }
}

/// The (type, data) chunks of a GLB body, each bounds-checked.
fn glb_chunks(data: &[u8]) -> Res<Vec<([u8; 4], &[u8])>> {
    let mut chunks = Vec::new();
    let mut at = 0usize;
    while at < data.len() {
        let trunc = || format!("GLB chunk header at byte {} is truncated", at + 12);
        let len = le_u32(data, at).ok_or_else(trunc)? as usize;
        let kind: [u8; 4] = data
            .get(at + 4..at + 8)
            .and_then(|k| k.try_into().ok())
            .ok_or_else(trunc)?;
        let start = at + 8;
        let chunk = start
            .checked_add(len)
            .and_then(|end| data.get(start..end))
            .ok_or_else(|| {
                format!(
                    "GLB chunk at byte {} declares {len} bytes, past the end of the file",
                    at + 12
                )
            })?;
        chunks.push((kind, chunk));
        at = start + len;
    }
    Ok(chunks)
}

/// Parses and validates the glTF JSON; also returns it as a plain value for object names.
fn parse_document(json: &[u8]) -> Res<(gltf::Document, Value)> {
    // Names are read separately: the gltf crate drops them without its `names` feature.
    let names: Value =
        serde_json::from_slice(json).map_err(|e| format!("not valid glTF JSON: {e}"))?;
    check_version(&names)?;
    let root: gltf::json::Root =
        serde_json::from_slice(json).map_err(|e| format!("not valid glTF JSON: {e}"))?;
    check_position_indices(&root)?;
    let mut problems = Vec::new();
    root.validate(&root, gltf::json::Path::new, &mut |path, error| {
        let path = path().to_string();
        // POSITION min/max are required by the spec but often missing; they are not needed here.
        let min_max = path.ends_with(".min") || path.ends_with(".max");
        if !(min_max && error == ValidationError::Missing) {
            problems.push(format!("{path}: {error:?}"));
        }
    });
    if !problems.is_empty() {
        return Err(format!("invalid glTF: {}", problems.join("; ")));
    }
    Ok((gltf::Document::from_json_without_validation(root), names))
}

/// Refuses an asset whose `asset.version` is not 2.x (glTF 1.0 has another schema: its meshes,
/// accessors and nodes are keyed objects, which would otherwise read as an empty scene).
fn check_version(value: &Value) -> Res<()> {
    let version = value.get("asset").and_then(|a| a.get("version"));
    match version.and_then(Value::as_str) {
        Some(v) if v == "2" || v.starts_with("2.") => Ok(()),
        Some(v) => {
            let shown: String = v.chars().take(16).collect();
            Err(format!(
                "asset.version is \"{}\": only glTF 2.0 is supported (convert glTF 1.0 files, e.g. with gltf-pipeline)",
                shown.escape_debug()
            ))
        }
        None => Err("asset.version is missing: not a glTF 2.0 file".into()),
    }
}

/// Refuses POSITION indices past the accessor list (the gltf crate's validator would panic).
fn check_position_indices(root: &gltf::json::Root) -> Res<()> {
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            let pos = prim.attributes.get(&Checked::Valid(Semantic::Positions));
            if let Some(index) = pos.filter(|i| i.value() >= root.accessors.len()) {
                return Err(format!(
                    "mesh {m} primitive {p}: POSITION accessor {} does not exist ({} accessors)",
                    index.value(),
                    root.accessors.len()
                ));
            }
        }
    }
    Ok(())
}

/// One primitive of one mesh instance, with everything needed to read it.
struct Part<'a> {
    /// "mesh M primitive P", the prefix of error messages.
    ctx: String,
    /// Node-to-model transform (model units).
    matrix: Mat4,
    /// Label from the material, mesh or node name.
    label: Option<Label>,
    positions: gltf::Accessor<'a>,
    normals: Option<gltf::Accessor<'a>>,
    indices: Option<gltf::Accessor<'a>>,
}

impl Part<'_> {
    /// Number of triangles the part declares (unchecked counts, for the limits).
    fn triangle_count(&self) -> usize {
        self.indices.as_ref().unwrap_or(&self.positions).count() / 3
    }

    /// The accessors the part reads.
    fn accessors(&self) -> impl Iterator<Item = &gltf::Accessor<'_>> {
        std::iter::once(&self.positions)
            .chain(self.normals.as_ref())
            .chain(self.indices.as_ref())
    }
}

/// The name of `doc[kind][index]`, if any.
fn name_of<'v>(names: &'v Value, kind: &str, index: usize) -> Option<&'v str> {
    names.get(kind)?.get(index)?.get("name")?.as_str()
}

/// The container label a glTF object name stands for, if any.
fn name_label(name: Option<&str>) -> Option<Label> {
    Label::from_name(name?).filter(|l| NAMED_LABELS.contains(l))
}

/// Every primitive of every mesh instance of the chosen scene, in traversal order.
fn plan_parts<'a>(doc: &'a gltf::Document, names: &Value) -> Res<Vec<Part<'a>>> {
    let mut parts = Vec::new();
    let mut hidden = Vec::new();
    for (node, mesh, matrix) in mesh_instances(doc)? {
        let det = Mat3::from_mat4(matrix).determinant();
        if !det.is_finite() {
            return Err(format!("node {} has a non-finite transform", node.index()));
        }
        if det == 0.0 {
            hidden.push(node.index()); // A zero scale hides the node: it has no area to import.
            continue;
        }
        let mesh_label = name_label(name_of(names, "meshes", mesh.index()))
            .or_else(|| name_label(name_of(names, "nodes", node.index())));
        for prim in mesh.primitives() {
            let ctx = format!("mesh {} primitive {}", mesh.index(), prim.index());
            let material = prim.material().index();
            let label = material
                .and_then(|m| name_label(name_of(names, "materials", m)))
                .or(mesh_label);
            parts.push(plan_part(&prim, ctx, matrix, label)?);
        }
    }
    if parts.is_empty() && !hidden.is_empty() {
        let list: Vec<String> = hidden.iter().take(8).map(|n| n.to_string()).collect();
        return Err(format!(
            "every mesh node has a zero scale (a singular transform, determinant 0: node {}{}), so nothing is visible to import",
            list.join(", "),
            if hidden.len() > 8 { ", …" } else { "" }
        ));
    }
    Ok(parts)
}

/// Checks the mode and attributes of one primitive.
fn plan_part<'a>(
    prim: &gltf::Primitive<'a>,
    ctx: String,
    matrix: Mat4,
    label: Option<Label>,
) -> Res<Part<'a>> {
    let mode = prim.mode();
    if mode != Mode::Triangles {
        return Err(format!(
            "{ctx}: primitive mode {} ({mode:?}) is not supported, only TRIANGLES (4)",
            mode.as_gl_enum()
        ));
    }
    let positions = prim
        .get(&Semantic::Positions)
        .ok_or_else(|| format!("{ctx}: no POSITION attribute"))?;
    Ok(Part {
        ctx,
        matrix,
        label,
        positions,
        normals: prim.get(&Semantic::Normals),
        indices: prim.indices(),
    })
}

/// Nodes with a mesh in the chosen scene, with their node-to-model transforms.
fn mesh_instances(doc: &gltf::Document) -> Res<Vec<(gltf::Node<'_>, gltf::Mesh<'_>, Mat4)>> {
    let mut seen = vec![false; doc.nodes().count()];
    let mut stack: Vec<_> = scene_roots(doc)
        .into_iter()
        .rev()
        .map(|n| (n, Mat4::IDENTITY))
        .collect();
    let mut out = Vec::new();
    while let Some((node, parent)) = stack.pop() {
        let i = node.index();
        if seen.get(i).copied().unwrap_or(true) {
            return Err(format!(
                "node {i} is reached twice in the scene graph (a cycle or a shared child)"
            ));
        }
        seen[i] = true;
        let local = Mat4::from_cols_array_2d(&node.transform().matrix());
        if !local.is_finite() {
            return Err(format!("node {i} has a non-finite transform"));
        }
        let world = parent * local;
        if let Some(mesh) = node.mesh() {
            out.push((node.clone(), mesh, world));
        }
        let children: Vec<_> = node.children().collect();
        stack.extend(children.into_iter().rev().map(|c| (c, world)));
    }
    Ok(out)
}

/// Root nodes: those of the default scene, else of scene 0, else every node that is no child.
fn scene_roots(doc: &gltf::Document) -> Vec<gltf::Node<'_>> {
    if let Some(scene) = doc.default_scene().or_else(|| doc.scenes().next()) {
        return scene.nodes().collect();
    }
    let mut is_child = vec![false; doc.nodes().count()];
    for child in doc.nodes().flat_map(|n| n.children()) {
        if let Some(flag) = is_child.get_mut(child.index()) {
            *flag = true;
        }
    }
    doc.nodes().filter(|n| !is_child[n.index()]).collect()
}

/// Enforces `max_triangles`, and 3 vertices per allowed triangle, before anything is read.
fn check_counts(parts: &[Part], max_triangles: usize) -> Res<()> {
    let tris = parts
        .iter()
        .fold(0usize, |n, p| n.saturating_add(p.triangle_count()));
    if tris > max_triangles {
        return Err(format!(
            "the scene has {tris} triangles, more than max_triangles = {max_triangles}"
        ));
    }
    let verts = parts
        .iter()
        .fold(0usize, |n, p| n.saturating_add(p.positions.count()));
    let max_verts = max_triangles.saturating_mul(3).min(u32::MAX as usize);
    if verts > max_verts {
        return Err(format!(
            "the scene has {verts} vertices, more than {max_verts} (3 × max_triangles = {max_triangles})"
        ));
    }
    Ok(())
}

/// Buffer data by buffer index; `None` for buffers no part reads.
type Buffers<'b> = Vec<Option<Cow<'b, [u8]>>>;

/// Loads the buffers the parts read: the GLB BIN chunk, `data:` URIs or files beside the asset.
fn load_buffers<'b>(
    doc: &gltf::Document,
    parts: &[Part],
    bin: Option<&'b [u8]>,
    dir: &Path,
    max_bytes: u64,
) -> Res<Buffers<'b>> {
    let mut needed = vec![false; doc.buffers().count()];
    for view in parts
        .iter()
        .flat_map(|p| p.accessors())
        .filter_map(|a| a.view())
    {
        if let Some(flag) = needed.get_mut(view.buffer().index()) {
            *flag = true;
        }
    }
    let mut out: Buffers = Vec::with_capacity(needed.len());
    for buffer in doc.buffers() {
        let data = if needed[buffer.index()] {
            Some(load_buffer(&buffer, bin, dir, max_bytes)?)
        } else {
            None
        };
        out.push(data);
    }
    Ok(out)
}

/// Loads one buffer and checks it holds at least its declared `byteLength`.
fn load_buffer<'b>(
    buffer: &gltf::Buffer,
    bin: Option<&'b [u8]>,
    dir: &Path,
    max_bytes: u64,
) -> Res<Cow<'b, [u8]>> {
    let i = buffer.index();
    let data = match buffer.source() {
        Source::Bin => Cow::Borrowed(bin.ok_or_else(|| {
            format!("buffer {i} refers to the GLB BIN chunk, but the file has none")
        })?),
        Source::Uri(uri) => {
            Cow::Owned(load_uri(uri, dir, max_bytes).map_err(|e| format!("buffer {i}: {e}"))?)
        }
    };
    if data.len() < buffer.length() {
        return Err(format!(
            "buffer {i} holds {} bytes, less than its byteLength {}",
            data.len(),
            buffer.length()
        ));
    }
    Ok(data)
}

/// The bytes behind a buffer URI: a base64 `data:` URI or a file inside `dir`.
fn load_uri(uri: &str, dir: &Path, max_bytes: u64) -> Res<Vec<u8>> {
    if uri.len() >= 5 && uri[..5].eq_ignore_ascii_case("data:") {
        return decode_data_uri(uri);
    }
    let rel = safe_relative_path(uri)?;
    let full = dir.join(rel);
    check_inside(dir, &full, uri)?;
    read_limited(&full, max_bytes, &format!("buffer file \"{uri}\""))
}

/// Decodes a `data:[<mime>];base64,<payload>` URI.
fn decode_data_uri(uri: &str) -> Res<Vec<u8>> {
    const ENGINE: GeneralPurpose = GeneralPurpose::new(
        &base64::alphabet::STANDARD,
        GeneralPurposeConfig::new().with_decode_padding_mode(DecodePaddingMode::Indifferent),
    );
    let shown: String = uri.chars().take(48).collect();
    let (header, payload) = uri
        .split_once(',')
        .ok_or_else(|| format!("data URI \"{shown}…\" has no ','"))?;
    let is_base64 = header.len() >= 7 && header[header.len() - 7..].eq_ignore_ascii_case(";base64");
    if !is_base64 {
        return Err(format!("data URI \"{shown}…\" is not base64-encoded"));
    }
    ENGINE
        .decode(payload.trim())
        .map_err(|e| format!("data URI \"{shown}…\" is not valid base64: {e}"))
}

/// Turns a relative URI into a path inside the asset folder; refuses schemes, absolute paths and `..`.
fn safe_relative_path(uri: &str) -> Res<PathBuf> {
    let first = uri.split(['/', '\\']).next().unwrap_or_default();
    if let Some((scheme, _)) = first.split_once(':') {
        return Err(format!(
            "URI \"{uri}\" uses the scheme \"{scheme}:\"; only data: URIs and relative paths are allowed"
        ));
    }
    let decoded =
        percent_decode(uri).ok_or_else(|| format!("URI \"{uri}\" has invalid percent-encoding"))?;
    if decoded.contains('\0') {
        return Err(format!(
            "URI \"{}\" contains a NUL character, which no file name can hold",
            uri.escape_debug()
        ));
    }
    if decoded.starts_with(['/', '\\']) {
        return Err(format!(
            "URI \"{uri}\" is an absolute path; only relative paths are allowed"
        ));
    }
    let mut path = PathBuf::new();
    for seg in decoded.split(['/', '\\']) {
        match seg {
            "" | "." => {}
            ".." => return Err(format!("URI \"{uri}\" leaves the asset's folder ('..')")),
            s if s.contains(':') => return Err(format!("URI \"{uri}\" is not a relative path")),
            s => path.push(s),
        }
    }
    let plain = path.components().all(|c| matches!(c, Component::Normal(_)));
    if path.as_os_str().is_empty() || !plain || path.is_absolute() {
        return Err(format!(
            "URI \"{uri}\" does not name a file inside the asset's folder"
        ));
    }
    Ok(path)
}

/// Decodes `%XX` escapes; `None` for a malformed escape or non-UTF-8 result.
fn percent_decode(s: &str) -> Option<String> {
    let bytes = s.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = s.get(i + 1..i + 3)?;
            if !hex.bytes().all(|b| b.is_ascii_hexdigit()) {
                return None;
            }
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// Refuses a buffer file that resolves (through symbolic links) outside the asset folder.
fn check_inside(dir: &Path, full: &Path, uri: &str) -> Res<()> {
    let open_err = |e: io::Error| format!("cannot open buffer file \"{uri}\": {e}");
    let dir = dir.canonicalize().map_err(open_err)?;
    let full = full.canonicalize().map_err(open_err)?;
    if !full.starts_with(&dir) {
        return Err(format!("URI \"{uri}\" resolves outside the asset's folder"));
    }
    Ok(())
}

/// The bytes of an accessor, bounds-checked: element `i` is `bytes[i * stride..][..elem]`.
struct AccessorBytes<'b> {
    bytes: &'b [u8],
    stride: usize,
    elem: usize,
    count: usize,
}

impl<'b> AccessorBytes<'b> {
    /// Element `i < count` (in bounds by construction).
    fn element(&self, i: usize) -> &'b [u8] {
        &self.bytes[i * self.stride..i * self.stride + self.elem]
    }
}

/// Locates a non-sparse accessor of `elem`-byte elements, checking it fits its view and buffer.
fn accessor_bytes<'b>(
    acc: &gltf::Accessor,
    role: &str,
    elem: usize,
    buffers: &'b [Option<Cow<'_, [u8]>>],
) -> Res<AccessorBytes<'b>> {
    let a = acc.index();
    if acc.sparse().is_some() {
        return Err(format!(
            "{role} accessor {a} is sparse, which is not supported"
        ));
    }
    let view = acc
        .view()
        .ok_or_else(|| format!("{role} accessor {a} has no buffer view"))?;
    let (v, b) = (view.index(), view.buffer().index());
    let stride = view.stride().unwrap_or(elem);
    if stride < elem {
        return Err(format!(
            "{role} accessor {a}: byteStride {stride} of buffer view {v} is less than the element size {elem}"
        ));
    }
    let view_end = view.offset().checked_add(view.length());
    if view_end.is_none_or(|end| end > view.buffer().length()) {
        return Err(format!("buffer view {v} runs past the end of buffer {b}"));
    }
    let count = acc.count();
    if count == 0 {
        return Ok(AccessorBytes {
            bytes: &[],
            stride,
            elem,
            count,
        });
    }
    let need = (count - 1)
        .checked_mul(stride)
        .and_then(|x| x.checked_add(elem))
        .and_then(|x| x.checked_add(acc.offset()))
        .filter(|&need| need <= view.length())
        .ok_or_else(|| format!("{role} accessor {a} runs past the end of buffer view {v}"))?;
    // Both ends lie inside the view, which lies inside the buffer's declared length.
    let (start, end) = (view.offset() + acc.offset(), view.offset() + need);
    let data = buffers
        .get(b)
        .and_then(|d| d.as_deref())
        .unwrap_or_default();
    let bytes = data
        .get(start..end)
        .ok_or_else(|| format!("{role} accessor {a} runs past the end of buffer {b}"))?;
    Ok(AccessorBytes {
        bytes,
        stride,
        elem,
        count,
    })
}

/// Reads a float32 VEC3 accessor (POSITION or NORMAL), model units; every value must be finite.
fn read_vec3s(acc: &gltf::Accessor, role: &str, buffers: &[Option<Cow<[u8]>>]) -> Res<Vec<Vec3>> {
    let a = acc.index();
    if acc.data_type() != DataType::F32 || acc.dimensions() != Dimensions::Vec3 {
        return Err(format!(
            "{role} accessor {a} must be float32 VEC3, found {:?} {:?}",
            acc.data_type(),
            acc.dimensions()
        ));
    }
    let data = accessor_bytes(acc, role, 12, buffers)?;
    let mut out = Vec::with_capacity(data.count);
    for i in 0..data.count {
        let e = data.element(i);
        let f = |k: usize| f32::from_le_bytes([e[k], e[k + 1], e[k + 2], e[k + 3]]);
        let v = Vec3::new(f(0), f(4), f(8));
        if !v.is_finite() {
            return Err(format!("{role} accessor {a} element {i} is not finite"));
        }
        out.push(v);
    }
    Ok(out)
}

/// Reads an unsigned SCALAR index accessor (u8, u16 or u32); every index must be < `vertices`.
fn read_indices(
    acc: &gltf::Accessor,
    vertices: usize,
    buffers: &[Option<Cow<[u8]>>],
) -> Res<Vec<u32>> {
    let a = acc.index();
    let elem = match (acc.data_type(), acc.dimensions()) {
        (DataType::U8, Dimensions::Scalar) => 1,
        (DataType::U16, Dimensions::Scalar) => 2,
        (DataType::U32, Dimensions::Scalar) => 4,
        (t, d) => {
            return Err(format!(
                "indices accessor {a} must be an unsigned 8, 16 or 32-bit SCALAR, found {t:?} {d:?}"
            ))
        }
    };
    let data = accessor_bytes(acc, "indices", elem, buffers)?;
    let mut out = Vec::with_capacity(data.count);
    for i in 0..data.count {
        let e = data.element(i);
        let index = match elem {
            1 => u32::from(e[0]),
            2 => u32::from(u16::from_le_bytes([e[0], e[1]])),
            _ => u32::from_le_bytes([e[0], e[1], e[2], e[3]]),
        };
        if index as usize >= vertices {
            return Err(format!(
                "indices accessor {a} element {i} is {index}, out of range for {vertices} vertices"
            ));
        }
        out.push(index);
    }
    Ok(out)
}

/// The mesh being assembled, before scaling, centring, labelling and normal completion.
#[derive(Default)]
struct Assembly {
    mesh: Mesh,
    /// Whether each vertex got a usable normal from a NORMAL attribute.
    has_normal: Vec<bool>,
    /// Label from a name, per triangle.
    labels: Vec<Option<Label>>,
}

/// Maps a model-frame vector to the world frame (before scaling).
fn up_to_world(v: Vec3, up: ModelUp) -> Vec3 {
    match up {
        ModelUp::Y => Vec3::new(v.x, -v.z, v.y),
        ModelUp::Z => v,
    }
}

/// Reads one part into `asm`, applying its node transform and the up-axis conversion.
fn read_part(
    part: &Part,
    buffers: &[Option<Cow<[u8]>>],
    up: ModelUp,
    asm: &mut Assembly,
) -> Res<()> {
    let positions = read_vec3s(&part.positions, "POSITION", buffers)?;
    let normals = match &part.normals {
        Some(acc) => Some(read_vec3s(acc, "NORMAL", buffers)?),
        None => None,
    };
    if let Some(n) = normals.as_ref().filter(|n| n.len() != positions.len()) {
        return Err(format!(
            "NORMAL has {} elements but POSITION has {}",
            n.len(),
            positions.len()
        ));
    }
    let indices = match &part.indices {
        Some(acc) => read_indices(acc, positions.len(), buffers)?,
        None => (0..positions.len() as u32).collect(),
    };
    if indices.len() % 3 != 0 {
        return Err(format!(
            "{} vertex indices is not a whole number of triangles",
            indices.len()
        ));
    }
    append_part(part, &positions, normals.as_deref(), &indices, up, asm);
    Ok(())
}

/// Transforms and appends checked vertex data; flips winding under a mirroring transform.
fn append_part(
    part: &Part,
    positions: &[Vec3],
    normals: Option<&[Vec3]>,
    indices: &[u32],
    up: ModelUp,
    asm: &mut Assembly,
) {
    let m = part.matrix;
    let normal_matrix = Mat3::from_mat4(m).inverse().transpose();
    let flip = Mat3::from_mat4(m).determinant() < 0.0;
    let base = asm.mesh.positions.len() as u32; // Fits: vertex total checked against u32::MAX.
    for (i, p) in positions.iter().enumerate() {
        asm.mesh
            .positions
            .push(up_to_world(m.transform_point3(*p), up));
        let n = normals.map_or(Vec3::ZERO, |n| (normal_matrix * n[i]).normalize_or_zero());
        asm.has_normal.push(n != Vec3::ZERO);
        asm.mesh.normals.push(up_to_world(n, up));
    }
    for t in indices.chunks_exact(3) {
        let [a, b, c] = [t[0] + base, t[1] + base, t[2] + base];
        asm.mesh
            .triangles
            .push(if flip { [a, c, b] } else { [a, b, c] });
        asm.labels.push(part.label);
    }
}

/// Scales, centres, orients, labels and completes the normals of the assembled mesh; also returns
/// the signed volume, m³, of a closed mesh that was inside out and got flipped.
fn finish(asm: Assembly, opts: &ImportOptions) -> Res<(Mesh, Option<f64>)> {
    let Assembly {
        mut mesh,
        has_normal,
        labels,
    } = asm;
    if mesh.triangles.is_empty() {
        return Err("the scene contains no triangles".into());
    }
    for p in &mut mesh.positions {
        *p *= opts.scale_m_per_unit;
    }
    if mesh.positions.iter().any(|p| !p.is_finite()) {
        return Err("positions overflow after transforms and scaling".into());
    }
    check_fans(&mesh, opts.max_fan_triangles)?;
    if opts.center {
        center(&mut mesh);
    }
    let flipped = orient_outward(&mut mesh, &has_normal);
    mesh.labels = label_triangles(&mesh, &labels);
    complete_normals(&mut mesh, &has_normal);
    Ok((mesh, flipped))
}

/// Refuses a mesh with more than `max` triangles meeting at one point (positions matched
/// exactly), before any BVH is built over it: O(n log n), by sorting the corner positions.
fn check_fans(mesh: &Mesh, max: usize) -> Res<()> {
    let key = |p: Vec3| [p.x + 0.0, p.y + 0.0, p.z + 0.0].map(f32::to_bits);
    let mut corners: Vec<[u32; 3]> = Vec::with_capacity(3 * mesh.triangle_count());
    for i in 0..mesh.triangle_count() {
        let [a, b, c] = mesh.corners(i).map(key);
        corners.push(a);
        if b != a {
            corners.push(b);
        }
        if c != a && c != b {
            corners.push(c);
        }
    }
    corners.sort_unstable();
    let widest = corners.chunk_by(|a, b| a == b).max_by_key(|run| run.len());
    match widest {
        Some(run) if run.len() > max => {
            let p = run[0].map(f32::from_bits);
            Err(format!(
                "{} triangles meet at one point ({:.4}, {:.4}, {:.4}) m, more than max_fan_triangles = {max}: a fan of that many slivers makes the BVH build grow as the square of its size; re-mesh it (rings instead of a fan) or use fewer segments around the axis",
                run.len(),
                p[0],
                p[1],
                p[2]
            ))
        }
        _ => Ok(()),
    }
}

/// Turns an inside-out closed mesh (clockwise winding seen from outside: negative signed volume)
/// the right way out, so that the outer/inner wall labels, the rim and the wetted side come out
/// right: every triangle's winding is reversed, and NORMAL vectors that then oppose their faces
/// are negated. Returns the signed volume, m³, when it flipped.
///
/// Only a closed mesh (every edge shared by exactly two triangles) is judged: an open surface
/// has no inside, and the sign of its volume depends on the origin.
fn orient_outward(mesh: &mut Mesh, has_normal: &[bool]) -> Option<f64> {
    let volume = mesh.volume();
    if volume >= 0.0 || mesh.open_edge_count() != 0 {
        return None;
    }
    for t in &mut mesh.triangles {
        t.swap(1, 2);
    }
    let mut faces = vec![Vec3::ZERO; mesh.positions.len()];
    for i in 0..mesh.triangle_count() {
        let n = mesh.face_normal(i);
        for v in mesh.triangles[i] {
            faces[v as usize] += n;
        }
    }
    for ((n, face), &given) in mesh.normals.iter_mut().zip(&faces).zip(has_normal) {
        if given && n.dot(*face) < 0.0 {
            *n = -*n;
        }
    }
    Some(volume)
}

/// Moves the mesh so its bounding box is centred on x = y = 0 with its minimum z at 0, metres.
fn center(mesh: &mut Mesh) {
    if let Some((lo, hi)) = mesh.bounds() {
        let shift = Vec3::new(-(lo.x + hi.x) * 0.5, -(lo.y + hi.y) * 0.5, -lo.z);
        for p in &mut mesh.positions {
            *p += shift;
        }
    }
}

/// Named labels where present, [`classify`] elsewhere.
fn label_triangles(mesh: &Mesh, named: &[Option<Label>]) -> Vec<Label> {
    let (lo, hi) = mesh.bounds().unwrap_or((Vec3::ZERO, Vec3::ZERO));
    named
        .iter()
        .enumerate()
        .map(|(i, l)| l.unwrap_or_else(|| classify(mesh.corners(i), lo.z, hi.z)))
        .collect()
}

/// Geometric label of a triangle of an unlabelled container, world frame after centring, metres.
///
/// With `c` the centroid, `n` the unit face normal, `radial` = normalize(c.x, c.y) (zero on the
/// axis), `top` and `zmin` the highest and lowest z of the whole mesh:
/// - `n.z > 0.5` and `c.z > top − 0.15 (top − zmin)`: [`Label::Rim`];
/// - else `n.z > 0.5`: [`Label::InnerBottom`] if `c.z > zmin + 1e-4` (an upward face above the
///   table), else [`Label::OuterWall`];
/// - else `n.z < −0.5`: [`Label::OuterWall`] (the underside);
/// - else `n.xy · radial < 0` (facing the axis): [`Label::InnerWall`];
/// - else [`Label::OuterWall`].
///
/// It suits upright, roughly axisymmetric vessels centred on the z axis; a very shallow dish has its
/// inner bottom inside the top 15 % and gets it labelled rim.
fn classify(corners: [Vec3; 3], zmin: f32, top: f32) -> Label {
    let [a, b, c] = corners;
    let n = (b - a).cross(c - a).normalize_or_zero();
    let centroid = (a + b + c) / 3.0;
    let radial = centroid.truncate().normalize_or_zero();
    if n.z > 0.5 && centroid.z > top - 0.15 * (top - zmin) {
        Label::Rim
    } else if n.z > 0.5 {
        if centroid.z > zmin + 1e-4 {
            Label::InnerBottom
        } else {
            Label::OuterWall
        }
    } else if n.z < -0.5 {
        Label::OuterWall
    } else if n.truncate().dot(radial) < 0.0 {
        Label::InnerWall
    } else {
        Label::OuterWall
    }
}

/// Area-weighted face normals for vertices without a usable NORMAL; +z where none can be found.
fn complete_normals(mesh: &mut Mesh, has_normal: &[bool]) {
    if has_normal.iter().all(|&h| h) {
        return;
    }
    let mut sum = vec![Vec3::ZERO; mesh.positions.len()];
    for i in 0..mesh.triangle_count() {
        let n = mesh.face_normal(i); // Length is twice the area: area weighting.
        for v in mesh.triangles[i] {
            sum[v as usize] += n;
        }
    }
    for (v, n) in mesh.normals.iter_mut().enumerate() {
        if !has_normal[v] {
            *n = sum[v].try_normalize().unwrap_or(Vec3::Z);
        }
    }
}

/// Writes `mesh` as a glTF 2.0 binary (`.glb`), atomically (temporary file, then rename).
///
/// One mesh "container" with one TRIANGLES primitive per label present, each with its own material
/// named [`Label::name`]; float32 positions (model units = metres) and normals, u32 indices, in
/// one buffer. World z-up becomes glTF y-up: world (x, y, z) is written as (x, z, −y).
pub fn export_glb(mesh: &Mesh, path: &Path) -> io::Result<()> {
    let (json, bin) = build_gltf(mesh)?;
    crate::io::write_atomically(path, &glb_bytes(&json, &bin)?)
}

/// An `InvalidInput` error.
fn invalid(message: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, message)
}

/// Refuses a mesh that cannot be written as valid glTF.
fn check_exportable(mesh: &Mesh) -> io::Result<()> {
    let n = mesh.positions.len();
    if mesh.triangles.is_empty() {
        return Err(invalid("cannot export a mesh without triangles".into()));
    }
    if mesh.labels.len() != mesh.triangles.len() || mesh.normals.len() != n {
        return Err(invalid(format!(
            "inconsistent mesh: {} triangles, {} labels, {n} positions, {} normals",
            mesh.triangles.len(),
            mesh.labels.len(),
            mesh.normals.len()
        )));
    }
    if mesh.triangles.iter().flatten().any(|&i| i as usize >= n) {
        return Err(invalid(format!(
            "a triangle index is out of range for {n} vertices"
        )));
    }
    let finite = |v: &Vec<Vec3>| v.iter().all(|p| p.is_finite());
    if !finite(&mesh.positions) || !finite(&mesh.normals) {
        return Err(invalid(
            "the mesh has non-finite positions or normals".into(),
        ));
    }
    Ok(())
}

/// Maps a world-frame vector to the glTF y-up model frame.
fn world_to_model(v: Vec3) -> Vec3 {
    Vec3::new(v.x, v.z, -v.y)
}

/// Vertices (model frame) and local indices of the triangles of one label, in first-use order.
fn label_part(mesh: &Mesh, label: Label) -> (Vec<Vec3>, Vec<Vec3>, Vec<u32>) {
    let mut local = vec![u32::MAX; mesh.positions.len()];
    let (mut pos, mut nrm, mut idx) = (Vec::new(), Vec::new(), Vec::new());
    let tris = mesh
        .triangles
        .iter()
        .zip(&mesh.labels)
        .filter(|(_, l)| **l == label);
    for v in tris.flat_map(|(t, _)| *t) {
        let v = v as usize;
        if local[v] == u32::MAX {
            local[v] = pos.len() as u32;
            pos.push(world_to_model(mesh.positions[v]));
            nrm.push(world_to_model(mesh.normals[v]));
        }
        idx.push(local[v]);
    }
    (pos, nrm, idx)
}

/// Appends a 4-byte-aligned buffer view holding `bytes`; returns its index.
fn push_view(bin: &mut Vec<u8>, views: &mut Vec<Value>, bytes: &[u8], target: u32) -> usize {
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    views.push(json!({
        "buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len(), "target": target
    }));
    bin.extend_from_slice(bytes);
    views.len() - 1
}

/// Little-endian bytes of float vectors.
fn vec3_bytes(v: &[Vec3]) -> Vec<u8> {
    v.iter()
        .flat_map(|p| p.to_array())
        .flat_map(f32::to_le_bytes)
        .collect()
}

/// Builds the glTF JSON document and its binary buffer.
fn build_gltf(mesh: &Mesh) -> io::Result<(Value, Vec<u8>)> {
    check_exportable(mesh)?;
    let (mut bin, mut views, mut accessors) = (Vec::new(), Vec::new(), Vec::new());
    let (mut primitives, mut materials) = (Vec::new(), Vec::new());
    for label in Label::ALL {
        let (pos, nrm, idx) = label_part(mesh, label);
        if idx.is_empty() {
            continue;
        }
        let (lo, hi) = pos
            .iter()
            .fold((pos[0], pos[0]), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
        let pv = push_view(&mut bin, &mut views, &vec3_bytes(&pos), GL_ARRAY_BUFFER);
        let nv = push_view(&mut bin, &mut views, &vec3_bytes(&nrm), GL_ARRAY_BUFFER);
        let idx_bytes: Vec<u8> = idx.iter().flat_map(|i| i.to_le_bytes()).collect();
        let iv = push_view(&mut bin, &mut views, &idx_bytes, GL_ELEMENT_ARRAY_BUFFER);
        let a = accessors.len();
        accessors.push(
            json!({"bufferView": pv, "componentType": GL_FLOAT, "count": pos.len(),
            "type": "VEC3", "min": lo.to_array(), "max": hi.to_array()}),
        );
        accessors.push(
            json!({"bufferView": nv, "componentType": GL_FLOAT, "count": nrm.len(),
            "type": "VEC3"}),
        );
        accessors.push(json!({"bufferView": iv, "componentType": GL_UNSIGNED_INT,
            "count": idx.len(), "type": "SCALAR"}));
        primitives.push(
            json!({"attributes": {"POSITION": a, "NORMAL": a + 1}, "indices": a + 2,
            "material": materials.len(), "mode": 4}),
        );
        materials.push(json!({"name": label.name(), "pbrMetallicRoughness":
            {"baseColorFactor": [0.8, 0.8, 0.8, 1.0], "metallicFactor": 0.0, "roughnessFactor": 0.5}}));
    }
    let doc = json!({
        "asset": {"version": "2.0", "generator": "liquidsim"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "name": "container"}],
        "meshes": [{"name": "container", "primitives": primitives}],
        "materials": materials,
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": bin.len()}],
    });
    Ok((doc, bin))
}

/// Serialises a GLB: header, JSON chunk padded with spaces, BIN chunk padded with zeros.
fn glb_bytes(json: &Value, bin: &[u8]) -> io::Result<Vec<u8>> {
    let mut text = serde_json::to_vec(json).map_err(io::Error::other)?;
    while !text.len().is_multiple_of(4) {
        text.push(b' ');
    }
    let mut bin = bin.to_vec();
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let total = 12 + 8 + text.len() + if bin.is_empty() { 0 } else { 8 + bin.len() };
    let total =
        u32::try_from(total).map_err(|_| invalid(format!("{total} bytes is too large for GLB")))?;
    let mut out = Vec::with_capacity(total as usize);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&total.to_le_bytes());
    for (kind, data) in [(b"JSON", &text), (b"BIN\0", &bin)] {
        if !data.is_empty() {
            out.extend_from_slice(&(data.len() as u32).to_le_bytes());
            out.extend_from_slice(kind);
            out.extend_from_slice(data);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f32::consts::TAU;

    /// Outer radius, inner radius, height and bottom thickness of the test cup, metres.
    const R: f32 = 0.04;
    const RI: f32 = 0.037;
    const H: f32 = 0.1;
    const B: f32 = 0.005;

    /// A closed thin-walled cup revolved from its profile, one label per profile segment,
    /// triangles oriented outward, flat normals, triangles grouped by label id.
    fn cup(segments: usize) -> Mesh {
        let profile = [
            ((0.0, 0.0), (R, 0.0), Label::OuterWall, Vec3::NEG_Z),
            ((R, 0.0), (R, H), Label::OuterWall, Vec3::X),
            ((RI, H), (RI, B), Label::InnerWall, Vec3::NEG_X),
            ((RI, B), (0.0, B), Label::InnerBottom, Vec3::Z),
            ((R, H), (RI, H), Label::Rim, Vec3::Z),
        ];
        let mut mesh = Mesh::default();
        for &((r0, z0), (r1, z1), label, out) in &profile {
            for s in 0..segments {
                let (t0, t1) = (
                    TAU * s as f32 / segments as f32,
                    TAU * (s + 1) as f32 / segments as f32,
                );
                let at = |r: f32, z: f32, t: f32| Vec3::new(r * t.cos(), r * t.sin(), z);
                let (a, b, c, d) = (
                    at(r0, z0, t0),
                    at(r0, z0, t1),
                    at(r1, z1, t1),
                    at(r1, z1, t0),
                );
                let mid = Vec3::new(((t0 + t1) / 2.0).cos(), ((t0 + t1) / 2.0).sin(), 1.0);
                // Expected outward direction: radial profiles rotate with the segment.
                let out = if out.z == 0.0 {
                    Vec3::new(mid.x * out.x, mid.y * out.x, 0.0)
                } else {
                    out
                };
                for tri in [[a, b, c], [a, c, d]] {
                    add_triangle(&mut mesh, tri, out, label);
                }
            }
        }
        mesh
    }

    /// Adds a triangle with its own vertices, oriented so its normal points along `out`.
    fn add_triangle(mesh: &mut Mesh, [a, b, c]: [Vec3; 3], out: Vec3, label: Label) {
        let n = (b - a).cross(c - a);
        if n.length() < 1e-12 {
            return;
        }
        let tri = if n.dot(out) < 0.0 {
            [a, c, b]
        } else {
            [a, b, c]
        };
        let base = mesh.positions.len() as u32;
        let unit = (tri[1] - tri[0]).cross(tri[2] - tri[0]).normalize();
        mesh.positions.extend(tri);
        mesh.normals.extend([unit; 3]);
        mesh.triangles.push([base, base + 1, base + 2]);
        mesh.labels.push(label);
    }

    fn no_center() -> ImportOptions {
        ImportOptions {
            center: false,
            ..ImportOptions::default()
        }
    }

    /// Asserts `got` holds the triangles of `want` in label order, corners within 1e-6 m.
    fn assert_same_triangles(want: &Mesh, got: &Mesh) {
        assert_eq!(got.triangle_count(), want.triangle_count());
        let mut order: Vec<usize> = (0..want.triangle_count()).collect();
        order.sort_by_key(|&i| want.labels[i] as u8);
        for (g, &w) in order.iter().enumerate() {
            assert_eq!(got.labels[g], want.labels[w], "label of triangle {g}");
            for (p, q) in got.corners(g).iter().zip(want.corners(w)) {
                assert!(
                    (*p - q).abs().max_element() <= 1e-6,
                    "triangle {g}: {p} vs {q}"
                );
            }
        }
    }

    /// Writes `json` with its buffer as the external file `bin_name` beside `name`.
    fn write_gltf(dir: &Path, name: &str, mut json: Value, bin: &[u8], bin_name: &str) -> PathBuf {
        json["buffers"][0]["uri"] = json!(bin_name);
        fs::write(dir.join(bin_name), bin).unwrap();
        let path = dir.join(name);
        fs::write(&path, serde_json::to_vec(&json).unwrap()).unwrap();
        path
    }

    /// Writes a GLB from `json` and `bin`.
    fn write_glb(dir: &Path, name: &str, json: &Value, bin: &[u8]) -> PathBuf {
        let path = dir.join(name);
        fs::write(&path, glb_bytes(json, bin).unwrap()).unwrap();
        path
    }

    /// The import error message of a GLB built from `json` and the cup's buffer.
    fn error_of(json: &Value, bin: &[u8]) -> String {
        let dir = tempfile::tempdir().unwrap();
        let path = write_glb(dir.path(), "bad.glb", json, bin);
        let err = import(&path, &no_center()).expect_err("import should fail");
        assert!(err.to_string().contains("bad.glb"), "{err}");
        err.message
    }

    #[test]
    fn round_trip_reproduces_labelled_cup() {
        let dir = tempfile::tempdir().unwrap();
        let mesh = cup(24);
        let path = dir.path().join("cup.glb");
        export_glb(&mesh, &path).unwrap();
        let back = import(&path, &no_center()).unwrap();
        assert_same_triangles(&mesh, &back);
        assert!((back.volume() - mesh.volume()).abs() < 1e-12);
        let counts: Vec<usize> = [
            Label::OuterWall,
            Label::InnerWall,
            Label::InnerBottom,
            Label::Rim,
        ]
        .map(|l| back.labels.iter().filter(|x| **x == l).count())
        .to_vec();
        assert_eq!(counts, vec![24 + 48, 48, 24, 48]);
        for (i, n) in back.normals.iter().enumerate() {
            assert!((n.length() - 1.0).abs() < 1e-5, "normal {i}");
        }
        // Only the final file remains: the temporary file was renamed.
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn exported_glb_is_well_formed() {
        let (json, bin) = build_gltf(&cup(8)).unwrap();
        let bytes = glb_bytes(&json, &bin).unwrap();
        assert_eq!(&bytes[..4], b"glTF");
        assert_eq!(le_u32(&bytes, 8), Some(bytes.len() as u32));
        assert_eq!(bytes.len() % 4, 0);
        let (text, blob) = parse_glb(&bytes).unwrap();
        assert_eq!(text.len() % 4, 0);
        assert_eq!(blob.map(<[u8]>::len), Some(bin.len()));
        let doc = gltf::Gltf::from_slice(&bytes).expect("the gltf crate accepts it");
        assert_eq!(doc.meshes().count(), 1);
        assert_eq!(doc.meshes().next().unwrap().primitives().count(), 4);
        let names: Vec<&str> = (0..4)
            .map(|i| json["materials"][i]["name"].as_str().unwrap())
            .collect();
        assert_eq!(names, ["outer_wall", "inner_wall", "inner_bottom", "rim"]);
        assert_eq!(json["meshes"][0]["name"], "container");
        // Model y is world z: the POSITION max y of the outer wall is the cup height.
        assert!((json["accessors"][0]["max"][1].as_f64().unwrap() - f64::from(H)).abs() < 1e-7);
    }

    #[test]
    fn gltf_with_external_bin_matches_glb() {
        let dir = tempfile::tempdir().unwrap();
        let mesh = cup(12);
        let (json, bin) = build_gltf(&mesh).unwrap();
        let path = write_gltf(dir.path(), "cup.gltf", json, &bin, "cup.bin");
        let back = import(&path, &no_center()).unwrap();
        assert_same_triangles(&mesh, &back);
        // Content decides, not the extension: a GLB named .gltf still imports.
        let glb = dir.path().join("really_binary.gltf");
        export_glb(&mesh, &glb).unwrap();
        assert_same_triangles(&mesh, &import(&glb, &no_center()).unwrap());
    }

    #[test]
    fn base64_data_uri_buffer_imports() {
        let dir = tempfile::tempdir().unwrap();
        let mesh = cup(6);
        let (mut json, bin) = build_gltf(&mesh).unwrap();
        let b64 = base64::engine::general_purpose::STANDARD.encode(&bin);
        json["buffers"][0]["uri"] = json!(format!("data:application/octet-stream;base64,{b64}"));
        let path = dir.path().join("inline.gltf");
        fs::write(&path, serde_json::to_vec(&json).unwrap()).unwrap();
        assert_same_triangles(&mesh, &import(&path, &no_center()).unwrap());
    }

    #[test]
    fn escaping_uris_are_refused_with_the_uri_in_the_message() {
        let dir = tempfile::tempdir().unwrap();
        let sub = dir.path().join("asset");
        fs::create_dir(&sub).unwrap();
        let (json, bin) = build_gltf(&cup(6)).unwrap();
        fs::write(dir.path().join("x.bin"), &bin).unwrap(); // Reachable if '..' were allowed.
        for uri in [
            "../x.bin",
            "/etc/passwd",
            "http://example.com/x.bin",
            "file:///etc/passwd",
            "a/%2e%2e/../x.bin",
        ] {
            let mut json = json.clone();
            json["buffers"][0]["uri"] = json!(uri);
            let path = sub.join("evil.gltf");
            fs::write(&path, serde_json::to_vec(&json).unwrap()).unwrap();
            let err = import(&path, &no_center()).expect_err(uri);
            assert!(err.message.contains(uri), "{uri}: {err}");
        }
    }

    #[test]
    fn truncated_and_garbage_files_are_errors() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("cup.glb");
        export_glb(&cup(6), &path).unwrap();
        let bytes = fs::read(&path).unwrap();
        let cut = dir.path().join("cut.glb");
        let n = bytes.len();
        for len in [
            0,
            1,
            4,
            8,
            11,
            12,
            16,
            19,
            20,
            27,
            100,
            n / 2,
            n - 100,
            n - 4,
            n - 1,
        ] {
            fs::write(&cut, &bytes[..len]).unwrap();
            assert!(import(&cut, &no_center()).is_err(), "cut at {len}");
        }
        // A header length below the header size (the gltf crate would underflow on it).
        let mut short = bytes.clone();
        short[8..12].copy_from_slice(&4u32.to_le_bytes());
        fs::write(&cut, &short).unwrap();
        assert!(import(&cut, &no_center()).is_err());
        // Pseudo-random garbage, with and without the GLB magic.
        let mut state = 0x2545_f491_4f6c_dd1du64;
        for round in 0..20 {
            let mut junk: Vec<u8> = (0..(round * 37 + 3))
                .map(|_| {
                    state ^= state << 13;
                    state ^= state >> 7;
                    state ^= state << 17;
                    state as u8
                })
                .collect();
            if round % 2 == 0 && junk.len() >= 4 {
                junk[..4].copy_from_slice(b"glTF");
            }
            fs::write(&cut, &junk).unwrap();
            assert!(import(&cut, &no_center()).is_err(), "garbage round {round}");
        }
    }

    #[test]
    fn corrupted_bytes_never_panic() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("cup.glb");
        export_glb(&cup(4), &path).unwrap();
        let bytes = fs::read(&path).unwrap();
        let bad = dir.path().join("bad.glb");
        for i in (0..bytes.len()).step_by(7) {
            let mut b = bytes.clone();
            b[i] ^= 0x5a;
            fs::write(&bad, &b).unwrap();
            let _ = import(&bad, &no_center()); // Ok or Err; reaching here means no panic.
        }
    }

    #[test]
    fn bad_accessors_and_buffers_are_reported() {
        let (json, bin) = build_gltf(&cup(6)).unwrap();
        let edit = |f: &dyn Fn(&mut Value)| {
            let mut j = json.clone();
            f(&mut j);
            error_of(&j, &bin)
        };
        let m = edit(&|j| j["accessors"][0]["count"] = json!(100_000));
        assert!(
            m.contains(
                "mesh 0 primitive 0: POSITION accessor 0 runs past the end of buffer view 0"
            ),
            "{m}"
        );
        let m = edit(&|j| j["accessors"][1]["byteOffset"] = json!(4_000_000_000u64));
        assert!(
            m.contains("NORMAL accessor 1 runs past the end of buffer view 1"),
            "{m}"
        );
        let m = edit(&|j| j["bufferViews"][2]["byteLength"] = json!(1_000_000));
        assert!(
            m.contains("buffer view 2 runs past the end of buffer 0"),
            "{m}"
        );
        let m = edit(&|j| j["buffers"][0]["byteLength"] = json!(bin.len() + 1));
        assert!(
            m.contains(&format!(
                "buffer 0 holds {} bytes, less than its byteLength {}",
                bin.len(),
                bin.len() + 1
            )),
            "{m}"
        );
        let m = edit(&|j| j["accessors"][0]["componentType"] = json!(5123));
        assert!(
            m.contains("POSITION accessor 0 must be float32 VEC3"),
            "{m}"
        );
        let m = edit(&|j| j["accessors"][2]["componentType"] = json!(5126));
        assert!(m.contains("indices accessor 2 must be an unsigned"), "{m}");
        let m = edit(&|j| j["meshes"][0]["primitives"][1]["mode"] = json!(1));
        assert!(
            m.contains("mesh 0 primitive 1: primitive mode 1 (Lines) is not supported"),
            "{m}"
        );
        let m = edit(&|j| {
            j["accessors"][0]["sparse"] = json!({"count": 1,
            "indices": {"bufferView": 2, "componentType": 5125}, "values": {"bufferView": 0}})
        });
        assert!(m.contains("POSITION accessor 0 is sparse"), "{m}");
        let m = edit(&|j| j["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = json!(99));
        assert!(m.contains("POSITION accessor 99 does not exist"), "{m}");
        let m = edit(&|j| j["bufferViews"][0]["byteStride"] = json!(8));
        assert!(
            m.contains("byteStride 8 of buffer view 0 is less than the element size 12"),
            "{m}"
        );
        let m = edit(&|j| j["nodes"][0]["children"] = json!([0]));
        assert!(m.contains("node 0 is reached twice"), "{m}");
        let m = edit(&|j| j["meshes"][0]["primitives"] = json!([]));
        assert!(
            m.contains("invalid glTF") || m.contains("no triangles"),
            "{m}"
        );
    }

    #[test]
    fn out_of_range_index_and_nan_are_reported() {
        let (json, bin) = build_gltf(&cup(6)).unwrap();
        let view = |i: usize| json["bufferViews"][i]["byteOffset"].as_u64().unwrap() as usize;
        let mut b = bin.clone();
        b[view(2)..view(2) + 4].copy_from_slice(&1_000_000u32.to_le_bytes());
        let m = error_of(&json, &b);
        assert!(
            m.contains("indices accessor 2 element 0 is 1000000, out of range"),
            "{m}"
        );
        let mut b = bin.clone();
        b[view(0)..view(0) + 4].copy_from_slice(&f32::NAN.to_le_bytes());
        let m = error_of(&json, &b);
        assert!(
            m.contains("POSITION accessor 0 element 0 is not finite"),
            "{m}"
        );
    }

    #[test]
    fn limits_are_enforced_with_numbers() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("cup.glb");
        let mesh = cup(24);
        export_glb(&mesh, &path).unwrap();
        let opts = ImportOptions {
            max_triangles: 1,
            ..no_center()
        };
        let m = import(&path, &opts).unwrap_err().message;
        assert!(
            m.contains(&format!(
                "{} triangles, more than max_triangles = 1",
                mesh.triangle_count()
            )),
            "{m}"
        );
        let size = fs::metadata(&path).unwrap().len();
        let opts = ImportOptions {
            max_file_bytes: 100,
            ..no_center()
        };
        let m = import(&path, &opts).unwrap_err().message;
        assert!(
            m.contains(&format!("{size} bytes, more than max_file_bytes = 100")),
            "{m}"
        );
        // External buffer files are checked too.
        let (json, bin) = build_gltf(&mesh).unwrap();
        let gltf = write_gltf(dir.path(), "cup.gltf", json, &bin, "cup.bin");
        let json_len = fs::metadata(&gltf).unwrap().len();
        let opts = ImportOptions {
            max_file_bytes: bin.len() as u64 - 1,
            ..no_center()
        };
        assert!(json_len < bin.len() as u64 - 1);
        let m = import(&gltf, &opts).unwrap_err().message;
        assert!(
            m.contains(&format!(
                "buffer file \"cup.bin\" is {} bytes, more than max_file_bytes",
                bin.len()
            )),
            "{m}"
        );
    }

    /// JSON and buffer of one unlabelled, non-indexed triangle with the given model corners.
    fn triangle_asset(corners: [Vec3; 3]) -> (Value, Vec<u8>) {
        let bin = vec3_bytes(&corners);
        let (lo, hi) = (
            corners[0].min(corners[1]).min(corners[2]),
            corners[0].max(corners[1]).max(corners[2]),
        );
        let json = json!({
            "asset": {"version": "2.0"},
            "nodes": [{"mesh": 0}],
            "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
            "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                "min": lo.to_array(), "max": hi.to_array()}],
            "bufferViews": [{"buffer": 0, "byteLength": bin.len()}],
            "buffers": [{"byteLength": bin.len()}],
        });
        (json, bin)
    }

    #[test]
    fn up_axis_and_scale_map_a_known_vertex() {
        let dir = tempfile::tempdir().unwrap();
        let corners = [
            Vec3::new(1.0, 2.0, 3.0),
            Vec3::new(2.0, 2.0, 3.0),
            Vec3::new(1.0, 3.0, 3.0),
        ];
        let (json, bin) = triangle_asset(corners);
        let path = write_glb(dir.path(), "tri.glb", &json, &bin);
        let y = import(&path, &no_center()).unwrap();
        assert_eq!(y.positions[0], Vec3::new(1.0, -3.0, 2.0));
        let z = import(
            &path,
            &ImportOptions {
                up: ModelUp::Z,
                ..no_center()
            },
        )
        .unwrap();
        assert_eq!(z.positions[0], Vec3::new(1.0, 2.0, 3.0));
        let mm = ImportOptions {
            scale_m_per_unit: 0.001,
            ..no_center()
        };
        let s = import(&path, &mm).unwrap();
        assert!((s.positions[0] - Vec3::new(0.001, -0.003, 0.002)).length() < 1e-9);
        // Computed normal: the model triangle faces +z, which is world −y for a y-up model.
        assert!(
            (y.normals[0] - Vec3::NEG_Y).length() < 1e-6,
            "{}",
            y.normals[0]
        );
        assert!((z.normals[0] - Vec3::Z).length() < 1e-6);
        for bad in [0.0, -1.0, f32::NAN, f32::INFINITY] {
            let opts = ImportOptions {
                scale_m_per_unit: bad,
                ..no_center()
            };
            assert!(import(&path, &opts)
                .unwrap_err()
                .message
                .contains("scale_m_per_unit"));
        }
    }

    #[test]
    fn centring_puts_the_base_on_the_origin() {
        let dir = tempfile::tempdir().unwrap();
        let mut mesh = cup(16);
        for p in &mut mesh.positions {
            *p += Vec3::new(0.3, -0.2, 0.7);
        }
        let path = dir.path().join("off.glb");
        export_glb(&mesh, &path).unwrap();
        let (lo, hi) = import(&path, &ImportOptions::default())
            .unwrap()
            .bounds()
            .unwrap();
        assert!(((lo + hi) * 0.5).truncate().length() < 1e-6);
        assert!(lo.z.abs() < 1e-7 && (hi.z - H).abs() < 1e-6);
    }

    #[test]
    fn node_hierarchy_and_mirroring_are_applied() {
        let mesh = cup(16);
        let (mut json, bin) = build_gltf(&mesh).unwrap();
        json["nodes"] = json!([
            {"mesh": 0, "scale": [-1.0, 1.0, 1.0]},
            {"children": [0], "translation": [0.0, 0.5, 0.0], "rotation": [0.0, 0.0, 0.0, 1.0]},
        ]);
        json["scenes"] = json!([{"nodes": [1]}]);
        let dir = tempfile::tempdir().unwrap();
        let path = write_glb(dir.path(), "mirror.glb", &json, &bin);
        let back = import(&path, &no_center()).unwrap();
        let (lo, hi) = back.bounds().unwrap();
        assert!(
            (lo.z - 0.5).abs() < 1e-6 && (hi.z - 0.5 - H).abs() < 1e-6,
            "{lo} {hi}"
        );
        // Winding flipped under the mirror: still outward, same volume, normals agree with faces.
        assert!(
            (back.volume() - mesh.volume()).abs() < 1e-9,
            "{}",
            back.volume()
        );
        for i in 0..back.triangle_count() {
            let n = back.face_normal(i).normalize();
            let v = back.triangles[i][0] as usize;
            assert!(n.dot(back.normals[v]) > 0.99, "triangle {i}");
        }
        // The mirror maps x to −x: an original vertex with x > 0 appears with x < 0.
        let [a, _, _] = mesh.corners(
            mesh.labels
                .iter()
                .position(|l| *l == Label::OuterWall)
                .unwrap(),
        );
        assert!(back
            .positions
            .iter()
            .any(|p| (*p - Vec3::new(-a.x, a.y, a.z + 0.5)).length() < 1e-6));
    }

    #[test]
    fn unlabelled_cup_is_classified_geometrically() {
        let mesh = cup(32);
        let (mut json, bin) = build_gltf(&mesh).unwrap();
        json.as_object_mut().unwrap().remove("materials");
        for p in json["meshes"][0]["primitives"].as_array_mut().unwrap() {
            p.as_object_mut().unwrap().remove("material");
            p["attributes"].as_object_mut().unwrap().remove("NORMAL");
        }
        json["nodes"][0]["name"] = json!("cup");
        let dir = tempfile::tempdir().unwrap();
        let path = write_glb(dir.path(), "plain.glb", &json, &bin);
        let back = import(&path, &ImportOptions::default()).unwrap();
        assert_same_triangles(&mesh, &back);
        // Computed normals of a faceted cup point away from the solid: the inner wall's toward the axis.
        let inner = back
            .labels
            .iter()
            .position(|l| *l == Label::InnerWall)
            .unwrap();
        let v = back.triangles[inner][0] as usize;
        assert!(back.normals[v].truncate().dot(back.positions[v].truncate()) < 0.0);
    }

    /// A flat disc of radius 0.04 m fanned from its centre into `n` triangles, normals up.
    fn fan_disc(n: usize) -> Mesh {
        let mut mesh = Mesh::default();
        mesh.positions.push(Vec3::ZERO);
        mesh.normals.push(Vec3::Z);
        for k in 0..n {
            let a = TAU * k as f32 / n as f32;
            mesh.positions
                .push(Vec3::new(0.04 * a.cos(), 0.04 * a.sin(), 0.0));
            mesh.normals.push(Vec3::Z);
        }
        for k in 0..n as u32 {
            mesh.triangles.push([0, 1 + k, 1 + (k + 1) % n as u32]);
            mesh.labels.push(Label::InnerBottom);
        }
        mesh
    }

    #[test]
    fn fans_over_the_limit_are_refused_before_the_bvh() {
        // Before: a 50 000-segment cup's fans were accepted and took most of 52 s to build.
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("fan.glb");
        export_glb(&fan_disc(MAX_FAN_TRIANGLES + 1), &path).unwrap();
        let e = import(&path, &no_center()).unwrap_err().message;
        assert!(
            e.contains("8193 triangles meet at one point (0.0000, 0.0000, 0.0000) m")
                && e.contains("max_fan_triangles = 8192"),
            "{e}"
        );
        export_glb(&fan_disc(MAX_FAN_TRIANGLES), &path).unwrap();
        let ok = import(&path, &no_center()).unwrap();
        assert_eq!(ok.triangle_count(), MAX_FAN_TRIANGLES);
        let small = ImportOptions {
            max_fan_triangles: 16,
            ..no_center()
        };
        // A closed cup's axis fans count: 32 segments give 32 triangles at the bottom centres.
        export_glb(&cup(32), &path).unwrap();
        let e = import(&path, &small).unwrap_err().message;
        assert!(e.contains("32 triangles meet at one point"), "{e}");
    }

    #[test]
    fn inside_out_cup_is_flipped_and_labelled_right() {
        // Before: clockwise winding swapped the outer and inner wall labels and lost the rim.
        let mesh = crate::geometry::assets::default_mug(32);
        let mut inverted = mesh.clone();
        for t in &mut inverted.triangles {
            t.swap(1, 2);
        }
        for n in &mut inverted.normals {
            *n = -*n;
        }
        assert!(inverted.volume() < 0.0 && inverted.open_edge_count() == 0);
        let dir = tempfile::tempdir().unwrap();
        let unlabelled = |m: &Mesh, name: &str| {
            let (mut json, bin) = build_gltf(m).unwrap();
            json.as_object_mut().unwrap().remove("materials");
            for p in json["meshes"][0]["primitives"].as_array_mut().unwrap() {
                p.as_object_mut().unwrap().remove("material");
            }
            let path = write_glb(dir.path(), name, &json, &bin);
            import(&path, &no_center()).unwrap()
        };
        let right = unlabelled(&mesh, "right.glb");
        let back = unlabelled(&inverted, "inside_out.glb");
        // The same triangles, wound as the right-way-out cup, with its labels (rim included).
        assert_eq!(back.labels, right.labels);
        assert!(back.labels.contains(&Label::Rim) && back.labels.contains(&Label::InnerWall));
        for i in 0..back.triangle_count() {
            assert_eq!(back.corners(i), right.corners(i), "triangle {i}");
        }
        assert!((back.volume() - mesh.volume()).abs() < 1e-12 && back.volume() > 0.0);
        // The inward NORMALs were turned outward with the faces.
        for i in 0..back.triangle_count() {
            for v in back.triangles[i] {
                assert!(
                    back.normals[v as usize].dot(back.face_normal(i)) > 0.0,
                    "{i}"
                );
            }
        }
        // An open surface is not judged: a lone triangle keeps its winding.
        let (json, bin) = triangle_asset([Vec3::ZERO, Vec3::Z, Vec3::X]);
        let path = write_glb(dir.path(), "one.glb", &json, &bin);
        let one = import(&path, &no_center()).unwrap();
        assert_eq!(one.triangles, vec![[0, 1, 2]]);
    }

    #[test]
    fn nul_uri_old_version_and_zero_scale_each_say_what_is_wrong() {
        let (json, bin) = build_gltf(&cup(8)).unwrap();
        for uri in ["cup%00.bin", "cup\u{0}.bin"] {
            let mut j = json.clone();
            j["buffers"][0]["uri"] = json!(uri);
            let e = error_of(&j, &bin);
            assert!(
                e.contains("NUL character") && !e.contains("absolute"),
                "{e}"
            );
        }
        let mut j = json.clone();
        j["asset"]["version"] = json!("1.0");
        let e = error_of(&j, &bin);
        assert!(e.contains("asset.version is \"1.0\": only glTF 2.0"), "{e}");
        // A real glTF 1.0 document (keyed objects) gets the same message, not a schema error.
        let dir = tempfile::tempdir().unwrap();
        let old = dir.path().join("old.gltf");
        fs::write(
            &old,
            r#"{"asset":{"version":"1.0"},"meshes":{"m":{"primitives":[]}}}"#,
        )
        .unwrap();
        let e = import(&old, &no_center()).unwrap_err().message;
        assert!(e.contains("only glTF 2.0"), "{e}");
        let mut j = json.clone();
        j["nodes"][0]["scale"] = json!([0.0, 0.0, 0.0]);
        let e = error_of(&j, &bin);
        assert!(e.contains("zero scale") && e.contains("node 0"), "{e}");
        assert!(!e.contains("no triangles"), "{e}");
    }

    #[test]
    fn names_label_primitives_in_priority_order() {
        let (mut json, bin) = build_gltf(&cup(6)).unwrap();
        json.as_object_mut().unwrap().remove("materials");
        for p in json["meshes"][0]["primitives"].as_array_mut().unwrap() {
            p.as_object_mut().unwrap().remove("material");
        }
        json["meshes"][0]["name"] = json!("rim");
        json["nodes"][0]["name"] = json!("inner_wall");
        let dir = tempfile::tempdir().unwrap();
        let path = write_glb(dir.path(), "named.glb", &json, &bin);
        let back = import(&path, &no_center()).unwrap();
        assert!(back.labels.iter().all(|l| *l == Label::Rim));
        json["meshes"][0]["name"] = json!("liquid_surface"); // Not a container label: next name.
        let path = write_glb(dir.path(), "named.glb", &json, &bin);
        let back = import(&path, &no_center()).unwrap();
        assert!(back.labels.iter().all(|l| *l == Label::InnerWall));
    }

    #[test]
    fn empty_scene_is_an_error() {
        let (mut json, bin) = build_gltf(&cup(6)).unwrap();
        json["scenes"] = json!([{"nodes": []}]);
        assert!(error_of(&json, &bin).contains("no triangles"));
        assert!(export_glb(&Mesh::default(), Path::new("/nonexistent/x.glb")).is_err());
    }

    #[test]
    fn classify_follows_the_documented_rule() {
        let tri = |c: Vec3, n: Vec3| {
            let u = n.any_orthonormal_vector() * 0.001;
            let v = n.cross(u);
            [c - u - v, c + u - v, c + v]
        };
        let (zmin, top) = (0.0, 0.1);
        assert_eq!(
            classify(tri(Vec3::new(0.0, 0.038, 0.1), Vec3::Z), zmin, top),
            Label::Rim
        );
        assert_eq!(
            classify(tri(Vec3::new(0.0, 0.01, 0.005), Vec3::Z), zmin, top),
            Label::InnerBottom
        );
        assert_eq!(
            classify(tri(Vec3::new(0.0, 0.01, 0.0), Vec3::Z), zmin, top),
            Label::OuterWall
        );
        assert_eq!(
            classify(tri(Vec3::new(0.0, 0.01, 0.0), Vec3::NEG_Z), zmin, top),
            Label::OuterWall
        );
        assert_eq!(
            classify(tri(Vec3::new(0.03, 0.0, 0.05), Vec3::NEG_X), zmin, top),
            Label::InnerWall
        );
        assert_eq!(
            classify(tri(Vec3::new(0.03, 0.0, 0.05), Vec3::X), zmin, top),
            Label::OuterWall
        );
    }

    /// JSON pointers of every number in `v`.
    fn number_pointers(v: &Value, at: String, out: &mut Vec<String>) {
        match v {
            Value::Number(_) => out.push(at),
            Value::Array(a) => a
                .iter()
                .enumerate()
                .for_each(|(i, x)| number_pointers(x, format!("{at}/{i}"), out)),
            Value::Object(o) => o
                .iter()
                .for_each(|(k, x)| number_pointers(x, format!("{at}/{k}"), out)),
            _ => {}
        }
    }

    #[test]
    fn every_number_mutated_never_panics() {
        let (json, bin) = build_gltf(&cup(3)).unwrap();
        let mut pointers = Vec::new();
        number_pointers(&json, String::new(), &mut pointers);
        assert!(pointers.len() > 50, "{}", pointers.len());
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("mutant.glb");
        let values = [
            json!(0),
            json!(1),
            json!(-1),
            json!(3),
            json!(99),
            json!(4_294_967_295u64),
            json!(1e30),
            json!(0.5),
            json!("x"),
            Value::Null,
        ];
        let mut errors = 0;
        for ptr in &pointers {
            for value in &values {
                let mut j = json.clone();
                *j.pointer_mut(ptr).unwrap() = value.clone();
                fs::write(&path, glb_bytes(&j, &bin).unwrap()).unwrap();
                errors += usize::from(import(&path, &no_center()).is_err());
            }
        }
        assert!(errors > pointers.len(), "{errors} errors");
    }
}
