//! LS-DYNA keyword meshes (`.k`, `.key`, `.dyn`): the nodes, 8-node solids, parts and node
//! sets of a deck, read into a [`Mesh`] (`mesh.type = "file"` in a scenario).
//!
//! Read: `*KEYWORD` (with `LONG=Y` for long format throughout), `*NODE`, `*ELEMENT_SOLID`
//! (the one-card form, EID PID N1…N8, and the two-card form, EID PID then N1…N8), `*PART`
//! (title card, then PID), `*SET_NODE_LIST` and `*SET_SEGMENT` (with their `_TITLE` forms;
//! a segment must be a boundary face of the mesh), `*INCLUDE` (relative
//! to the including file) and `*END`. Any other keyword is skipped and named in
//! [`FileMesh::skipped`]. Cards are fixed width (`*NODE` an 8-character id and 16-character
//! coordinates, `*ELEMENT_SOLID` 8-character fields, the others 10; every field 20 in long
//! format: `LONG=Y` on `*KEYWORD`, or a `+` after the keyword) or free format (fields
//! separated by commas). Lines starting with `$` are comments.
//!
//! The node order of an LS-DYNA hexahedron (N1–N4 one face, N5–N8 the opposite one, N1–N4
//! turning right-handed towards it) is kcview's ([`crate::mesh::HEX_CORNERS`]). An element
//! whose volume is not positive at every corner (mirrored or inverted, with its nodes in the
//! wrong order), one with a repeated node (a degenerate hexahedron: a wedge or a tetrahedron),
//! a node referenced but not defined, a duplicate id and a part without elements are refused
//! with the file, the line and the id. Nodes no element uses are dropped (counted in
//! [`FileMesh::unused_nodes`]), and from the node sets too.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use crate::mesh::{Mesh, HEX_CORNERS};
use crate::Vec3;

/// What a deck gives: the mesh, each element's part, the parts and the node sets.
#[derive(Clone, Debug, Default)]
pub struct FileMesh {
    /// The nodes (in the deck's order, scaled) and the 8-node elements (in the deck's order).
    pub mesh: Mesh,
    /// The node id of each node.
    pub node_ids: Vec<i64>,
    /// How many nodes of the deck no element uses (dropped: they would carry no mass).
    pub unused_nodes: usize,
    /// The element id of each element.
    pub element_ids: Vec<i64>,
    /// The part id of each element.
    pub element_parts: Vec<i64>,
    /// Part id → title (empty where the deck has no `*PART` for it).
    pub parts: BTreeMap<i64, String>,
    /// Node sets: (id, title, node indices).
    pub node_sets: Vec<(i64, String, Vec<usize>)>,
    /// Segment sets (faces): (id, title, the four node indices of each segment).
    pub segment_sets: Vec<(i64, String, Vec<[usize; 4]>)>,
    /// Keywords read past without being used, each once, sorted.
    pub skipped: BTreeSet<String>,
}

impl FileMesh {
    /// The nodes of the set with this id, or with this title.
    pub fn node_set(&self, id: Option<i64>, title: Option<&str>) -> Option<&[usize]> {
        self.node_sets
            .iter()
            .find(|(i, t, _)| Some(*i) == id || (title.is_some_and(|w| w == t.as_str())))
            .map(|(_, _, nodes)| nodes.as_slice())
    }

    /// The segments of the segment set with this id, or with this title.
    pub fn segment_set(&self, id: Option<i64>, title: Option<&str>) -> Option<&[[usize; 4]]> {
        self.segment_sets
            .iter()
            .find(|(i, t, _)| Some(*i) == id || (title.is_some_and(|w| w == t.as_str())))
            .map(|(_, _, segments)| segments.as_slice())
    }
}

/// Why a deck could not be read: the file, the line (0: the file as a whole) and the reason.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}{}: {reason}", path.display(), if *line > 0 { format!(":{line}") } else { String::new() })]
pub struct MeshFileError {
    /// The file.
    pub path: PathBuf,
    /// The line (1-based; 0 for the file as a whole).
    pub line: usize,
    /// The reason.
    pub reason: String,
}

/// The block a data card belongs to.
#[derive(Clone, Debug, PartialEq)]
enum Block {
    None,
    Node,
    Solid {
        /// The first card of a two-card element: (EID, PID, its line).
        pending: Option<(i64, i64, usize)>,
    },
    Part {
        /// The title card has been read; the next card is PID.
        title: Option<String>,
    },
    NodeSet {
        /// A title card is expected first (`_TITLE`).
        expects_title: bool,
        title: String,
        /// The set's id once its first card is read.
        id: Option<i64>,
        /// A segment set (four nodes a card) rather than a node list.
        segments: bool,
    },
    Include,
    Skipped,
}

/// Where a card was read: the file and the line (0 where a format has no lines).
pub(crate) type At = (PathBuf, usize);

/// A segment as read: its four node ids, and where.
pub(crate) type Segment = ([i64; 4], At);

/// A mesh file being read (a keyword deck, or a Gmsh file through [`crate::gmsh`]): what
/// has been gathered so far, by id; [`Reader::finish`] checks it and builds the mesh.
#[derive(Default)]
pub(crate) struct Reader {
    nodes: Vec<Vec3>,
    node_ids: Vec<i64>,
    node_index: BTreeMap<i64, (usize, At)>,
    /// Elements (EID, PID, node ids), with where they were read.
    elements: Vec<(i64, i64, [i64; 8], At)>,
    element_seen: BTreeMap<i64, At>,
    parts: BTreeMap<i64, (String, At)>,
    /// Node sets (SID, title, node ids), with where they were read.
    node_sets: Vec<(i64, String, Vec<i64>, At)>,
    /// Segment sets (SID, title, segments of four node ids with where each was read).
    segment_sets: Vec<(i64, String, Vec<Segment>, At)>,
    skipped: BTreeSet<String>,
    long: bool,
    scale: f64,
    /// Files open now (for include cycles).
    open: Vec<PathBuf>,
}

/// Reads the deck at `path` with every coordinate multiplied by `scale`.
pub fn read(path: &Path, scale: f64) -> Result<FileMesh, MeshFileError> {
    let mut reader = Reader::new(scale);
    reader.file(path)?;
    reader.finish(path)
}

/// Reads a deck from `text`, as if from the file `path` (includes are resolved beside it).
pub fn parse(text: &str, path: &Path, scale: f64) -> Result<FileMesh, MeshFileError> {
    let mut reader = Reader::new(scale);
    reader.open.push(path.to_path_buf());
    reader.text(text, path)?;
    reader.finish(path)
}

pub(crate) fn error(path: &Path, line: usize, reason: impl Into<String>) -> MeshFileError {
    MeshFileError {
        path: path.to_path_buf(),
        line,
        reason: reason.into(),
    }
}

impl Reader {
    /// A reader that multiplies every coordinate by `scale`.
    pub(crate) fn new(scale: f64) -> Reader {
        Reader {
            scale,
            ..Reader::default()
        }
    }

    /// Node `id` at `x` (unscaled), read at `at`; a second definition of an id is refused.
    pub(crate) fn add_node(&mut self, id: i64, x: [f64; 3], at: At) -> Result<(), MeshFileError> {
        if let Some((_, (p, l))) = self.node_index.get(&id) {
            let first = if *l > 0 {
                format!(" (first at {}:{l})", p.display())
            } else {
                String::new()
            };
            return Err(error(
                &at.0,
                at.1,
                format!("node {id} is defined twice{first}"),
            ));
        }
        self.node_index.insert(id, (self.nodes.len(), at));
        self.node_ids.push(id);
        self.nodes.push(Vec3::from(x) * self.scale);
        Ok(())
    }

    /// Part `id` titled `title`, read at `at`.
    pub(crate) fn add_part(&mut self, id: i64, title: String, at: At) {
        self.parts.insert(id, (title, at));
    }

    /// A node set of node ids, and a segment set of four node ids a segment.
    pub(crate) fn add_sets(
        &mut self,
        nodes: Vec<(i64, String, Vec<i64>, At)>,
        segments: Vec<(i64, String, Vec<Segment>, At)>,
    ) {
        self.node_sets.extend(nodes);
        self.segment_sets.extend(segments);
    }

    fn file(&mut self, path: &Path) -> Result<(), MeshFileError> {
        if self.open.iter().any(|p| p == path) {
            return Err(error(path, 0, "includes itself (an *INCLUDE cycle)"));
        }
        let bytes = std::fs::read(path).map_err(|e| error(path, 0, format!("cannot read: {e}")))?;
        let text = String::from_utf8_lossy(&bytes).into_owned();
        self.open.push(path.to_path_buf());
        self.text(&text, path)?;
        self.open.pop();
        Ok(())
    }

    fn text(&mut self, text: &str, path: &Path) -> Result<(), MeshFileError> {
        let mut block = Block::None;
        let mut block_long = false;
        for (k, raw) in text.lines().enumerate() {
            let line = k + 1;
            let card = raw.trim_end_matches('\r');
            if card.starts_with('$') || card.trim().is_empty() {
                continue;
            }
            if let Some(keyword) = card.strip_prefix('*') {
                self.close(&block, path, line)?;
                let (name, long) = keyword_name(keyword);
                if name == "END" {
                    return Ok(());
                }
                if name == "KEYWORD" {
                    let upper = keyword.to_ascii_uppercase().replace(' ', "");
                    if upper.contains("LONG=Y") {
                        self.long = true;
                    } else if upper.contains("LONG=S") || upper.contains("LONG=N") {
                        self.long = false;
                    }
                }
                block_long = long.unwrap_or(self.long);
                block = match name.as_str() {
                    "KEYWORD" => Block::None,
                    "NODE" => Block::Node,
                    "ELEMENT_SOLID" => Block::Solid { pending: None },
                    "PART" => Block::Part { title: None },
                    "SET_NODE_LIST"
                    | "SET_NODE_LIST_TITLE"
                    | "SET_SEGMENT"
                    | "SET_SEGMENT_TITLE" => Block::NodeSet {
                        expects_title: name.ends_with("_TITLE"),
                        title: String::new(),
                        id: None,
                        segments: name.starts_with("SET_SEGMENT"),
                    },
                    "INCLUDE" => Block::Include,
                    _ => {
                        self.skipped.insert(format!("*{name}"));
                        Block::Skipped
                    }
                };
                continue;
            }
            let at = (path.to_path_buf(), line);
            // Element cards have 8-character fields, the others 10 (20 in long format).
            let (width, element_width) = if block_long { (20, 20) } else { (10, 8) };
            match &mut block {
                Block::None => {
                    return Err(error(path, line, "a data card before any keyword"));
                }
                Block::Skipped => {}
                Block::Node => {
                    let widths: &[usize] = if block_long {
                        &[20, 20, 20, 20]
                    } else {
                        &[8, 16, 16, 16]
                    };
                    let f = fields(card, widths);
                    let id = integer(&f, 0, "NID", path, line)?;
                    let mut x = [0.0; 3];
                    for (a, name) in ["X", "Y", "Z"].iter().enumerate() {
                        x[a] = real(&f, a + 1, name, path, line)?;
                    }
                    self.add_node(id, x, at)?;
                }
                Block::Solid { pending } => {
                    let f = fields(card, &[element_width; 10]);
                    let given = f.iter().filter(|s| !s.is_empty()).count();
                    let nodes_from =
                        |f: &[String], from: usize| -> Result<[i64; 8], MeshFileError> {
                            let mut n = [0i64; 8];
                            for (a, slot) in n.iter_mut().enumerate() {
                                *slot = integer(f, from + a, &format!("N{}", a + 1), path, line)?;
                            }
                            Ok(n)
                        };
                    match pending.take() {
                        Some((eid, pid, first)) => {
                            let n = nodes_from(&f, 0)?;
                            self.element(eid, pid, n, (path.to_path_buf(), first), path)?;
                        }
                        None if given > 2 => {
                            let eid = integer(&f, 0, "EID", path, line)?;
                            let pid = integer(&f, 1, "PID", path, line)?;
                            let n = nodes_from(&f, 2)?;
                            self.element(eid, pid, n, at, path)?;
                        }
                        None => {
                            let eid = integer(&f, 0, "EID", path, line)?;
                            let pid = integer(&f, 1, "PID", path, line)?;
                            *pending = Some((eid, pid, line));
                        }
                    }
                }
                Block::Part { title } => match title.take() {
                    None => *title = Some(card.trim().to_string()),
                    Some(heading) => {
                        let f = fields(card, &[width; 8]);
                        let pid = integer(&f, 0, "PID", path, line)?;
                        if let Some((_, (p, l))) = self.parts.get(&pid) {
                            return Err(error(
                                path,
                                line,
                                format!(
                                    "part {pid} is defined twice (first at {}:{l})",
                                    p.display()
                                ),
                            ));
                        }
                        self.parts.insert(pid, (heading, at));
                        // A deck may give several parts under one *PART.
                        *title = None;
                    }
                },
                Block::NodeSet {
                    expects_title,
                    title,
                    id,
                    segments,
                } => {
                    if *expects_title {
                        *title = card.trim().to_string();
                        *expects_title = false;
                    } else if id.is_none() {
                        let f = fields(card, &[width; 5]);
                        let sid = integer(&f, 0, "SID", path, line)?;
                        *id = Some(sid);
                        if *segments {
                            self.segment_sets.push((sid, title.clone(), Vec::new(), at));
                        } else {
                            self.node_sets.push((sid, title.clone(), Vec::new(), at));
                        }
                    } else if *segments {
                        let f = fields(card, &[width; 8]);
                        let mut n = [0i64; 4];
                        for (a, slot) in n.iter_mut().enumerate() {
                            *slot = integer(&f, a, &format!("N{}", a + 1), path, line)?;
                        }
                        let set = &mut self
                            .segment_sets
                            .last_mut()
                            .expect("the set's first card")
                            .2;
                        set.push((n, at));
                    } else {
                        let f = fields(card, &[width; 8]);
                        let set = &mut self.node_sets.last_mut().expect("the set's first card").2;
                        for (a, s) in f.iter().enumerate() {
                            if s.is_empty() {
                                continue;
                            }
                            let n = integer(&f, a, &format!("NID{}", a + 1), path, line)?;
                            if n != 0 {
                                set.push(n);
                            }
                        }
                    }
                }
                Block::Include => {
                    let name = card.trim();
                    let base = path.parent().unwrap_or(Path::new("."));
                    let included = base.join(name);
                    self.file(&included).map_err(|e| {
                        if e.line == 0 && e.path == included {
                            error(path, line, format!("*INCLUDE {name}: {}", e.reason))
                        } else {
                            e
                        }
                    })?;
                }
            }
        }
        self.close(&block, path, text.lines().count())
    }

    /// A block that ends: a two-card element or a part left without its second card.
    fn close(&self, block: &Block, path: &Path, line: usize) -> Result<(), MeshFileError> {
        match block {
            Block::Solid {
                pending: Some((eid, _, first)),
            } => Err(error(
                path,
                *first,
                format!("element {eid} has no card of nodes N1…N8 (line {line} starts a keyword or ends the file)"),
            )),
            Block::Part { title: Some(t) } if !t.is_empty() => Err(error(
                path,
                line,
                format!("*PART '{t}' has no card with its PID"),
            )),
            _ => Ok(()),
        }
    }

    /// Element `eid` of part `pid` on the nodes `nodes` (ids), read at `at`.
    pub(crate) fn element(
        &mut self,
        eid: i64,
        pid: i64,
        nodes: [i64; 8],
        at: At,
        path: &Path,
    ) -> Result<(), MeshFileError> {
        if let Some((p, l)) = self.element_seen.get(&eid) {
            return Err(error(
                path,
                at.1,
                format!(
                    "element {eid} is defined twice (first at {}:{l})",
                    p.display()
                ),
            ));
        }
        let distinct: BTreeSet<i64> = nodes.iter().copied().collect();
        if distinct.len() < 8 {
            return Err(error(
                path,
                at.1,
                format!(
                    "element {eid} repeats a node ({nodes:?}): a degenerate hexahedron (a wedge or a tetrahedron), which kcview does not take"
                ),
            ));
        }
        self.element_seen.insert(eid, at.clone());
        self.elements.push((eid, pid, nodes, at));
        Ok(())
    }

    /// Checks what was read (every node referenced defined, every element right-handed, every
    /// part used, every segment a boundary face) and builds the mesh.
    pub(crate) fn finish(self, path: &Path) -> Result<FileMesh, MeshFileError> {
        if self.nodes.is_empty() {
            return Err(error(path, 0, "no *NODE card"));
        }
        if self.elements.is_empty() {
            return Err(error(path, 0, "no *ELEMENT_SOLID card"));
        }
        // The nodes no element uses (free nodes, or those of elements kcview does not read)
        // are dropped: they would carry no mass.
        let mut used_node = vec![false; self.nodes.len()];
        for (_, _, ids, _) in &self.elements {
            for id in ids {
                if let Some((index, _)) = self.node_index.get(id) {
                    used_node[*index] = true;
                }
            }
        }
        let mut new_index = vec![usize::MAX; self.nodes.len()];
        let mut nodes = Vec::with_capacity(self.nodes.len());
        let mut node_ids = Vec::with_capacity(self.nodes.len());
        for (i, used) in used_node.iter().enumerate() {
            if *used {
                new_index[i] = nodes.len();
                nodes.push(self.nodes[i]);
                node_ids.push(self.node_ids[i]);
            }
        }
        let unused_nodes = self.nodes.len() - nodes.len();
        let mut hexes = Vec::with_capacity(self.elements.len());
        let mut element_ids = Vec::with_capacity(self.elements.len());
        let mut element_parts = Vec::with_capacity(self.elements.len());
        for (eid, pid, ids, (file, line)) in &self.elements {
            let mut hex = [0usize; 8];
            for (slot, id) in hex.iter_mut().zip(ids) {
                let Some((index, _)) = self.node_index.get(id) else {
                    return Err(error(
                        file,
                        *line,
                        format!("element {eid} uses node {id}, which no *NODE card defines"),
                    ));
                };
                *slot = new_index[*index];
            }
            let corners = hex.map(|i| nodes[i]);
            if let Some(corner) = smallest_corner_volume(&corners).filter(|(_, v)| *v <= 0.0) {
                return Err(error(
                    file,
                    *line,
                    format!(
                        "element {eid} is inverted or flat at its node N{} (edge triple product {:.3e} m³): its nodes are not in LS-DYNA's order (N1–N4 one face, turning right-handed towards N5–N8) or the element is mirrored",
                        corner.0 + 1,
                        corner.1
                    ),
                ));
            }
            hexes.push(hex);
            element_ids.push(*eid);
            element_parts.push(*pid);
        }
        let used: BTreeSet<i64> = element_parts.iter().copied().collect();
        for (pid, (title, (file, line))) in &self.parts {
            if !used.contains(pid) {
                return Err(error(
                    file,
                    *line,
                    format!("part {pid} ('{title}') has no element"),
                ));
            }
        }
        let mut parts: BTreeMap<i64, String> = used.iter().map(|&p| (p, String::new())).collect();
        for (pid, (title, _)) in self.parts {
            parts.insert(pid, title);
        }
        let mut node_sets = Vec::with_capacity(self.node_sets.len());
        for (sid, title, ids, (file, line)) in self.node_sets {
            let mut members = Vec::with_capacity(ids.len());
            for id in ids {
                let Some((index, _)) = self.node_index.get(&id) else {
                    return Err(error(
                        &file,
                        line,
                        format!("node set {sid} lists node {id}, which no *NODE card defines"),
                    ));
                };
                if new_index[*index] != usize::MAX {
                    members.push(new_index[*index]);
                }
            }
            members.sort_unstable();
            members.dedup();
            node_sets.push((sid, title, members));
        }
        let mesh = Mesh { nodes, hexes };
        // A segment is a boundary face of the mesh, in either orientation.
        let faces: BTreeMap<[usize; 4], crate::mesh::Face> = mesh
            .boundary_faces()
            .into_iter()
            .map(|f| {
                let mut key = f;
                key.sort_unstable();
                (key, f)
            })
            .collect();
        let mut segment_sets = Vec::with_capacity(self.segment_sets.len());
        for (sid, title, segments, _) in self.segment_sets {
            let mut picked = Vec::with_capacity(segments.len());
            for (ids, (file, line)) in segments {
                let mut key = [0usize; 4];
                for (slot, id) in key.iter_mut().zip(&ids) {
                    let index = self
                        .node_index
                        .get(id)
                        .map(|(i, _)| new_index[*i])
                        .filter(|&i| i != usize::MAX);
                    let Some(index) = index else {
                        return Err(error(
                            &file,
                            line,
                            format!("segment set {sid} lists node {id}, which no element uses"),
                        ));
                    };
                    *slot = index;
                }
                key.sort_unstable();
                let Some(face) = faces.get(&key) else {
                    return Err(error(
                        &file,
                        line,
                        format!(
                            "segment set {sid}: the segment of nodes {ids:?} is not a boundary face of the mesh"
                        ),
                    ));
                };
                picked.push(*face);
            }
            segment_sets.push((sid, title, picked));
        }
        Ok(FileMesh {
            mesh,
            node_ids,
            unused_nodes,
            element_ids,
            element_parts,
            parts,
            node_sets,
            segment_sets,
            skipped: self.skipped,
        })
    }
}

/// The keyword's name without options, upper case, and its format: `Some(true)` for a `+`
/// after it (long), `Some(false)` for a `-` (standard), none otherwise.
fn keyword_name(keyword: &str) -> (String, Option<bool>) {
    let keyword = keyword.trim_start();
    let word = keyword.split_whitespace().next().unwrap_or("");
    let (word, long) = if let Some(w) = word.strip_suffix('+') {
        (w, Some(true))
    } else if let Some(w) = word.strip_suffix('-') {
        (w, Some(false))
    } else {
        (word, None)
    };
    let long = long.or_else(|| match keyword[word.len()..].trim() {
        "+" => Some(true),
        "-" => Some(false),
        _ => None,
    });
    (word.to_ascii_uppercase(), long)
}

/// The fields of a card: split at commas (free format), else cut at the fixed `widths`; each
/// trimmed.
fn fields(card: &str, widths: &[usize]) -> Vec<String> {
    if card.contains(',') {
        return card.split(',').map(|s| s.trim().to_string()).collect();
    }
    let chars: Vec<char> = card.chars().collect();
    let mut out = Vec::with_capacity(widths.len());
    let mut at = 0;
    for &w in widths {
        let end = (at + w).min(chars.len());
        let field: String = if at < chars.len() {
            chars[at..end].iter().collect()
        } else {
            String::new()
        };
        out.push(field.trim().to_string());
        at += w;
    }
    out
}

fn integer(
    f: &[String],
    k: usize,
    name: &str,
    path: &Path,
    line: usize,
) -> Result<i64, MeshFileError> {
    let s = f.get(k).map(String::as_str).unwrap_or("");
    if s.is_empty() {
        return Err(error(
            path,
            line,
            format!("{name} (field {}) is missing", k + 1),
        ));
    }
    s.parse::<i64>()
        .ok()
        .or_else(|| {
            // Integers written as reals ("1.", "2.0e0") are common in generated decks.
            s.parse::<f64>()
                .ok()
                .filter(|v| v.fract() == 0.0 && v.abs() < 9e15)
                .map(|v| v as i64)
        })
        .ok_or_else(|| {
            error(
                path,
                line,
                format!("{name} (field {}) is not an integer: '{s}'", k + 1),
            )
        })
}

fn real(
    f: &[String],
    k: usize,
    name: &str,
    path: &Path,
    line: usize,
) -> Result<f64, MeshFileError> {
    let s = f.get(k).map(String::as_str).unwrap_or("");
    if s.is_empty() {
        // LS-DYNA reads a blank coordinate as 0.
        return Ok(0.0);
    }
    let v = parse_real(s).ok_or_else(|| {
        error(
            path,
            line,
            format!("{name} (field {}) is not a number: '{s}'", k + 1),
        )
    })?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(error(
            path,
            line,
            format!("{name} (field {}) is not finite: '{s}'", k + 1),
        ))
    }
}

/// A Fortran-style real: `1.5`, `1.5e-3`, `1.5d-3`, and the exponent without its letter
/// (`1.5-3`) that fixed-width decks use.
fn parse_real(s: &str) -> Option<f64> {
    let s = s.replace(['d', 'D'], "e");
    if let Ok(v) = s.parse::<f64>() {
        return Some(v);
    }
    let bytes = s.as_bytes();
    let split = (1..bytes.len())
        .rev()
        .find(|&i| (bytes[i] == b'-' || bytes[i] == b'+') && bytes[i - 1].is_ascii_digit())?;
    format!("{}e{}", &s[..split], &s[split..]).parse().ok()
}

/// The corner of a hexahedron where the triple product of its three edges (each taken along
/// the element's local axis) is smallest, with that product (m³, the corner's Jacobian
/// determinant times 8): positive at every corner for an element in kcview's (and LS-DYNA's)
/// order.
fn smallest_corner_volume(x: &[Vec3; 8]) -> Option<(usize, f64)> {
    (0..8)
        .map(|a| {
            // The three neighbours of corner a along the element's local axes.
            let along = |axis: usize| {
                (0..8)
                    .find(|&b| {
                        (0..3).all(|i| (HEX_CORNERS[b][i] == HEX_CORNERS[a][i]) == (i != axis))
                    })
                    .expect("a hexahedron corner has a neighbour along each axis")
            };
            let e = [0, 1, 2].map(|axis| {
                let b = along(axis);
                (x[b] - x[a]) * (HEX_CORNERS[b][axis] - HEX_CORNERS[a][axis]).signum()
            });
            (a, e[0].cross(&e[1]).dot(&e[2]))
        })
        .min_by(|p, q| p.1.total_cmp(&q.1))
}
