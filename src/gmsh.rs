//! Gmsh meshes (`.msh`, format 4.1, ASCII or binary), read with the `mshio` crate into the
//! same [`FileMesh`] as an LS-DYNA deck ([`crate::keyword`]).
//!
//! Read: the nodes, the 8-node hexahedra (element type 5) of the volumes, and the physical
//! groups (`$PhysicalNames`, the entities' physical tags): a physical volume's elements are a
//! part (the volume's first physical tag, else the entity's own tag), every physical group is
//! a node set of its elements' nodes, and a physical surface's 4-node quadrangles (type 3) are
//! a segment set (each must be a boundary face of the hexahedra). Gmsh's hexahedron node order
//! is kcview's. Any other element in a volume (tetrahedra, prisms, second order) is refused,
//! as are the checks of [`crate::keyword`] (inverted elements, undefined nodes).

use std::collections::BTreeMap;
use std::path::Path;

use mshio::mshfile::ElementType;

use crate::keyword::{error, FileMesh, MeshFileError, Reader};

/// Names the block of a Gmsh section (mshio keeps no line numbers) in an error's reason.
fn in_block(section: &'static str, dim: i32, tag: i32) -> impl Fn(MeshFileError) -> MeshFileError {
    move |mut e| {
        let entity = ["point", "curve", "surface", "volume"]
            .get(dim as usize)
            .copied()
            .unwrap_or("entity");
        e.reason = format!("{} (in the {section} block of {entity} {tag})", e.reason);
        e
    }
}

/// Reads the Gmsh file at `path` with every coordinate multiplied by `scale`.
pub fn read(path: &Path, scale: f64) -> Result<FileMesh, MeshFileError> {
    let bytes = std::fs::read(path).map_err(|e| error(path, 0, format!("cannot read: {e}")))?;
    parse(&bytes, path, scale)
}

/// Reads a Gmsh file from `bytes`, as if from the file `path`.
pub fn parse(bytes: &[u8], path: &Path, scale: f64) -> Result<FileMesh, MeshFileError> {
    let msh = mshio::parse_msh_bytes(bytes).map_err(|e| {
        let text = e.to_string();
        let first = text
            .lines()
            .next()
            .unwrap_or("not a Gmsh 4.1 file")
            .to_string();
        error(path, 0, format!("not a readable Gmsh 4.1 mesh: {first}"))
    })?;
    let at = || (path.to_path_buf(), 0);
    let names = physical_names(bytes);
    let mut reader = Reader::new(scale);
    let nodes = msh
        .data
        .nodes
        .as_ref()
        .ok_or_else(|| error(path, 0, "no $Nodes section"))?;
    // Dense node tags are implied (the first tag, then one more for every node, in block
    // order); sparse ones come with each block.
    let mut next = nodes.min_node_tag;
    for block in &nodes.node_blocks {
        let mut tags: Vec<(u64, usize)> = match &block.node_tags {
            Some(map) => map.iter().map(|(&t, &k)| (t, k)).collect(),
            None => (0..block.nodes.len())
                .map(|k| (next + k as u64, k))
                .collect(),
        };
        tags.sort_unstable_by_key(|&(_, k)| k);
        next += block.nodes.len() as u64;
        for (tag, k) in tags {
            let n = &block.nodes[k];
            reader
                .add_node(tag as i64, [n.x, n.y, n.z], at())
                .map_err(in_block("$Nodes", block.entity_dim, block.entity_tag))?;
        }
    }
    // The physical tags of each entity, by (dimension, tag).
    let mut physical: BTreeMap<(i32, i32), Vec<i32>> = BTreeMap::new();
    if let Some(entities) = &msh.data.entities {
        for v in &entities.volumes {
            physical.insert((3, v.tag), v.physical_tags.clone());
        }
        for s in &entities.surfaces {
            physical.insert((2, s.tag), s.physical_tags.clone());
        }
        for c in &entities.curves {
            physical.insert((1, c.tag), c.physical_tags.clone());
        }
        for p in &entities.points {
            physical.insert((0, p.tag), p.physical_tags.clone());
        }
    }
    let elements = msh
        .data
        .elements
        .as_ref()
        .ok_or_else(|| error(path, 0, "no $Elements section"))?;
    // Physical group (dimension, tag) → its nodes, and its quadrangles for surfaces.
    let mut group_nodes: BTreeMap<(i32, i32), Vec<i64>> = BTreeMap::new();
    let mut group_quads: BTreeMap<(i32, i32), Vec<[i64; 4]>> = BTreeMap::new();
    for block in &elements.element_blocks {
        let dim = block.entity_dim;
        let groups = physical
            .get(&(dim, block.entity_tag))
            .cloned()
            .unwrap_or_default();
        match (dim, block.element_type) {
            (3, ElementType::Hex8) => {
                let part = groups.first().copied().unwrap_or(block.entity_tag) as i64;
                reader.add_part(
                    part,
                    names.get(&(3, part as i32)).cloned().unwrap_or_default(),
                    at(),
                );
                for e in &block.elements {
                    let nodes: Vec<i64> = e.nodes.iter().map(|&n| n as i64).collect();
                    let block_of = || in_block("$Elements", dim, block.entity_tag);
                    let hex: [i64; 8] = nodes
                        .as_slice()
                        .try_into()
                        .map_err(|_| {
                            error(
                                path,
                                0,
                                format!(
                                    "element {} has {} nodes, not 8",
                                    e.element_tag,
                                    nodes.len()
                                ),
                            )
                        })
                        .map_err(block_of())?;
                    reader
                        .element(e.element_tag as i64, part, hex, at(), path)
                        .map_err(block_of())?;
                }
            }
            (3, other) => {
                return Err(error(
                    path,
                    0,
                    format!(
                        "volume {} has elements of type {other:?}; kcview takes 8-node hexahedra only (recombine and use a transfinite or structured mesh)",
                        block.entity_tag
                    ),
                ));
            }
            _ => {}
        }
        for &g in &groups {
            let set = group_nodes.entry((dim, g)).or_default();
            for e in &block.elements {
                set.extend(e.nodes.iter().map(|&n| n as i64));
            }
            if dim == 2 && block.element_type == ElementType::Qua4 {
                let quads = group_quads.entry((dim, g)).or_default();
                for e in &block.elements {
                    if let [a, b, c, d] = e.nodes[..] {
                        quads.push([a as i64, b as i64, c as i64, d as i64]);
                    }
                }
            }
        }
    }
    let title = |key: &(i32, i32)| names.get(key).cloned().unwrap_or_default();
    let node_sets = group_nodes
        .iter()
        .map(|(key, nodes)| (key.1 as i64, title(key), nodes.clone(), at()))
        .collect();
    let segment_sets = group_quads
        .iter()
        .map(|(key, quads)| {
            let segments = quads.iter().map(|q| (*q, at())).collect();
            (key.1 as i64, title(key), segments, at())
        })
        .collect();
    reader.add_sets(node_sets, segment_sets);
    reader.finish(path)
}

/// The `$PhysicalNames` section, (dimension, tag) → name; empty where there is none. It is
/// text even in a binary file.
fn physical_names(bytes: &[u8]) -> BTreeMap<(i32, i32), String> {
    let mut names = BTreeMap::new();
    let text = String::from_utf8_lossy(bytes);
    let Some(start) = text.find("$PhysicalNames") else {
        return names;
    };
    let section = &text[start..];
    let end = section.find("$EndPhysicalNames").unwrap_or(section.len());
    for line in section[..end].lines().skip(2) {
        let mut parts = line.splitn(3, char::is_whitespace);
        let (Some(dim), Some(tag), Some(name)) = (parts.next(), parts.next(), parts.next()) else {
            continue;
        };
        if let (Ok(dim), Ok(tag)) = (dim.parse(), tag.parse()) {
            names.insert((dim, tag), name.trim().trim_matches('"').to_string());
        }
    }
    names
}
