//! Sparse stencil storage: rows of gradient weights by node, replaced in place, with the
//! transposed index the force gather walks and the entries on mirror images of nodes.

use std::collections::HashMap;

use crate::symmetry::Symmetry;
use crate::Vec3;

/// Stencil rows before packing: for each row, its `(node, weight)` pairs.
pub type StencilRows = Vec<Vec<(usize, Vec3)>>;

/// Gradient weights of a set of rows (integration points or sub-cells), each row a span of
/// the entry arrays, with the transposed index so forces are gathered per node in a fixed
/// order (where they are).
///
/// Rows are replaced in place ([`Self::replace_rows`]): a new row is appended and its old span
/// left as a hole, and only the nodes the old and new rows hold are re-indexed, so a
/// conversion costs the rows it changes rather than the whole model. Every node's index keeps
/// its rows in increasing order, so the gather sums in the order of a fresh build, to the bit.
#[derive(Clone, Debug, Default)]
pub struct Stencils {
    /// Row r's entries are `spans[r][0]..spans[r][1]`.
    spans: Vec<[u32; 2]>,
    /// The node J of each entry.
    pub nodes: Vec<u32>,
    /// The reference-gradient weights g_rJ of the entries.
    weights: Weights,
    /// The transposed index over every row, or none where no force is gathered through all
    /// of them: the point rows, whose forces go through their octants or through
    /// [`NodalIntegration::point_gather`], and whose users scan them
    /// ([`NodalIntegration::point_rows_using_any`]).
    ///
    /// [`NodalIntegration::point_gather`]: super::NodalIntegration::point_gather
    /// [`NodalIntegration::point_rows_using_any`]: super::NodalIntegration::point_rows_using_any
    pub by_node: Option<Transposed>,
    /// Entries in no row's span, left by replaced rows.
    holes: usize,
}

/// Where the weights of a [`Stencils`]' entries are.
#[derive(Clone, Debug)]
enum Weights {
    /// One weight per entry, at the entry's position.
    Entries(Vec<Vec3>),
    /// Blocks that rows share: row r's weights are `pool[start[r]..]`, one per entry of its
    /// span. The FE octants of elements congruent by translation have the same weights
    /// ([`NodalIntegration::fe`]), so a structured mesh keeps one block per octant shape.
    ///
    /// [`NodalIntegration::fe`]: super::NodalIntegration::fe
    Shared { pool: Vec<Vec3>, start: Vec<u32> },
}

impl Default for Weights {
    fn default() -> Weights {
        Weights::Entries(Vec::new())
    }
}

/// A transposed index over some rows of a [`Stencils`]: node J's entries are
/// `spans[J][0]..spans[J][1]`, each naming its row and its entry in the stencils, rows in
/// increasing order.
#[derive(Clone, Debug, Default)]
pub struct Transposed {
    /// Node J's entries are `spans[J][0]..spans[J][1]`.
    spans: Vec<[u32; 2]>,
    /// The row of each entry; empty where [`Self::shift`] gives it.
    rows: Vec<u32>,
    /// Set when every row of the stencils is indexed and row r holds the entries
    /// `r << shift..(r + 1) << shift` (the 8 nodes of an FE octant's row, as every row of an
    /// FE model has until some row is replaced): an entry's row is then `entry >> shift`, and
    /// `rows` is not stored (4 bytes an entry).
    shift: Option<u32>,
    /// The entry's index into the stencils' `nodes` / `weights`.
    pub entries: Vec<u32>,
    /// Entries in no node's span, left by re-indexed nodes.
    holes: usize,
}

/// Holes are compacted away once they exceed this fraction of the live entries: the arrays
/// hold at most 1.25 times their entries, and a compaction (a fresh build, linear in the
/// model) comes once per that many replaced entries.
const HOLE_FRACTION: usize = 4;

/// An array position as stored in a span.
fn position(n: usize) -> u32 {
    u32::try_from(n).expect("stencil arrays hold fewer than 2^32 entries")
}

/// The range of a span.
fn range([a, b]: [u32; 2]) -> std::ops::Range<usize> {
    a as usize..b as usize
}

/// The shift s when row r of `spans` spans `r << s..(r + 1) << s` for every r.
fn uniform_shift(spans: &[[u32; 2]]) -> Option<u32> {
    let length = spans.first().map(|&[a, b]| b - a)?;
    let shift = length.checked_ilog2().filter(|&s| 1 << s == length)?;
    spans
        .iter()
        .enumerate()
        .all(|(r, &[a, b])| a as usize == r << shift && b - a == length)
        .then_some(shift)
}

impl Transposed {
    /// The index of the rows `keep` selects of the rows `spans` over the entries' `nodes`.
    fn of_rows(
        spans: &[[u32; 2]],
        nodes: &[u32],
        node_count: usize,
        keep: impl Fn(usize) -> bool,
    ) -> Transposed {
        let kept: Vec<usize> = (0..spans.len()).filter(|&r| keep(r)).collect();
        let shift = uniform_shift(spans).filter(|_| kept.len() == spans.len());
        let mut counts = vec![0usize; node_count + 1];
        for &r in &kept {
            for &j in &nodes[range(spans[r])] {
                counts[j as usize + 1] += 1;
            }
        }
        for j in 0..node_count {
            counts[j + 1] += counts[j];
        }
        let total = counts[node_count];
        let mut fill = counts;
        let mut rows = vec![0u32; if shift.is_some() { 0 } else { total }];
        let mut entries = vec![0u32; total];
        for r in kept {
            for e in range(spans[r]) {
                let j = nodes[e] as usize;
                if shift.is_none() {
                    rows[fill[j]] = r as u32;
                }
                entries[fill[j]] = position(e);
                fill[j] += 1;
            }
        }
        let spans = (0..node_count)
            .map(|j| {
                let end = fill[j];
                let start = if j == 0 { 0 } else { fill[j - 1] };
                [position(start), position(end)]
            })
            .collect();
        Transposed {
            spans,
            rows,
            shift,
            entries,
            holes: 0,
        }
    }

    /// Node J's positions in `entries` (and in the rows of [`Self::row`]).
    #[inline]
    pub fn range(&self, node: usize) -> std::ops::Range<usize> {
        range(self.spans[node])
    }

    /// The row of position k.
    #[inline]
    pub fn row(&self, k: usize) -> usize {
        match self.shift {
            Some(shift) => (self.entries[k] >> shift) as usize,
            None => self.rows[k] as usize,
        }
    }

    /// Re-indexes the nodes `touched` (sorted, distinct: those of the old and the new rows) of
    /// `stencils`, whose rows `replaced` were swapped in: each touched node keeps its entries
    /// of the other rows and takes those of the replaced rows, merged in row order, as a new
    /// span at the end.
    fn reindex(&mut self, stencils: &Stencils, replaced: &[usize], touched: &[u32]) {
        if let Some(shift) = self.shift.take() {
            // The rows are no longer laid out uniformly once some are replaced.
            self.rows = self.entries.iter().map(|&e| e >> shift).collect();
        }
        let mut is_replaced = vec![false; stencils.spans.len()];
        for &r in replaced {
            is_replaced[r] = true;
        }
        let mut fresh: Vec<(u32, u32, u32)> = replaced
            .iter()
            .flat_map(|&r| {
                range(stencils.spans[r]).map(move |e| (stencils.nodes[e], r as u32, position(e)))
            })
            .collect();
        fresh.sort_unstable();
        let mut next = 0;
        for &j in touched {
            let old = self.range(j as usize);
            self.holes += old.len();
            let first = next;
            while next < fresh.len() && fresh[next].0 == j {
                next += 1;
            }
            let start = position(self.rows.len());
            let mut new = fresh[first..next].iter().peekable();
            for k in old {
                let row = self.rows[k];
                if is_replaced[row as usize] {
                    continue;
                }
                while let Some(&&(_, r, e)) = new.peek().filter(|f| f.1 < row) {
                    self.rows.push(r);
                    self.entries.push(e);
                    new.next();
                }
                let entry = self.entries[k];
                self.rows.push(row);
                self.entries.push(entry);
            }
            for &(_, r, e) in new {
                self.rows.push(r);
                self.entries.push(e);
            }
            self.spans[j as usize] = [start, position(self.rows.len())];
        }
    }

    /// Memory held by the arrays (bytes).
    pub fn bytes(&self) -> usize {
        use std::mem::size_of_val;
        size_of_val(&self.spans[..]) + size_of_val(&self.rows[..]) + size_of_val(&self.entries[..])
    }
}

impl Stencils {
    /// Builds the arrays from rows of `(node, weight)` pairs, for `node_count` nodes.
    pub fn from_rows(rows: &[Vec<(usize, Vec3)>], node_count: usize) -> Stencils {
        let mut spans = Vec::with_capacity(rows.len());
        let mut nodes = Vec::new();
        let mut weights = Vec::new();
        for row in rows {
            let start = position(nodes.len());
            for &(j, g) in row {
                nodes.push(j as u32);
                weights.push(g);
            }
            spans.push([start, position(nodes.len())]);
        }
        Stencils::indexed(spans, nodes, Weights::Entries(weights), node_count)
    }

    /// Lets rows whose weights agree, entry for entry, within `tolerance` of the row's largest
    /// weight component share one copy of them (the first such row's), when that at least
    /// halves the weights held; otherwise leaves them as they are. The rows, their nodes and
    /// the transposed index do not change.
    pub fn share_equal_weights(&mut self, tolerance: f64) {
        let entries = self.nodes.len() - self.holes;
        let mut pool: Vec<Vec3> = Vec::new();
        let mut start = Vec::with_capacity(self.rows());
        let mut patterns = Patterns::default();
        for r in 0..self.rows() {
            let weights = self.row_weights(r);
            let found = patterns.find(weights, tolerance, |at: u32| {
                &pool[at as usize..at as usize + weights.len()]
            });
            start.push(found.unwrap_or_else(|key| {
                let at = position(pool.len());
                pool.extend_from_slice(weights);
                patterns.add(key, at);
                at
            }));
        }
        if 2 * pool.len() <= entries {
            self.weights = Weights::Shared { pool, start };
        }
    }

    /// Row r's positions in `nodes`.
    #[inline]
    pub fn range(&self, r: usize) -> std::ops::Range<usize> {
        range(self.spans[r])
    }

    /// Row r's nodes.
    pub fn row_nodes(&self, r: usize) -> &[u32] {
        &self.nodes[self.range(r)]
    }

    /// Row r's weights, one per entry of its span. Always inlined: the gradients of every
    /// point and sub-cell call it once per row.
    #[inline(always)]
    pub fn row_weights(&self, r: usize) -> &[Vec3] {
        match &self.weights {
            Weights::Entries(weights) => &weights[self.range(r)],
            Weights::Shared { pool, start } => {
                let at = start[r] as usize;
                &pool[at..at + self.range(r).len()]
            }
        }
    }

    /// Row r's entries.
    pub fn row(&self, r: usize) -> impl Iterator<Item = (usize, Vec3)> + '_ {
        self.row_nodes(r)
            .iter()
            .zip(self.row_weights(r))
            .map(|(&j, &g)| (j as usize, g))
    }

    /// The weight of entry e, in row r.
    #[inline]
    fn weight(&self, r: usize, e: usize) -> &Vec3 {
        match &self.weights {
            Weights::Entries(weights) => &weights[e],
            Weights::Shared { pool, start } => {
                &pool[start[r] as usize + e - self.spans[r][0] as usize]
            }
        }
    }

    /// Swaps in the rows `replaced` (`(row, entries)`, in increasing row order): each is
    /// appended and its old span left as a hole, and the transposed index, if kept, re-indexes
    /// the nodes of the old and the new rows only. Once the holes pass a quarter of the live
    /// entries the arrays are compacted in row order.
    pub fn replace_rows<'r>(
        &mut self,
        replaced: impl IntoIterator<Item = (usize, &'r [(usize, Vec3)])>,
        node_count: usize,
    ) {
        self.swap_rows(replaced, node_count);
    }

    /// [`Self::replace_rows`], returning, when it compacts, the position every entry had
    /// before, in the new order (for arrays kept beside the entries).
    fn swap_rows<'r>(
        &mut self,
        replaced: impl IntoIterator<Item = (usize, &'r [(usize, Vec3)])>,
        node_count: usize,
    ) -> Option<Vec<u32>> {
        let mut rows = Vec::new();
        // The nodes of the old and new rows, which the transposed index (if kept) re-indexes.
        let indexed = self.by_node.is_some();
        let mut touched = Vec::new();
        for (r, row) in replaced {
            assert!(
                rows.last().is_none_or(|&last| r > last),
                "replaced rows must be in increasing order"
            );
            let old = self.range(r);
            self.holes += old.len();
            if indexed {
                touched.extend_from_slice(&self.nodes[old]);
            }
            let start = position(self.nodes.len());
            self.nodes.extend(row.iter().map(|&(j, _)| j as u32));
            let weights = row.iter().map(|&(_, g)| g);
            match &mut self.weights {
                Weights::Entries(w) => w.extend(weights),
                Weights::Shared { pool, start: at } => {
                    at[r] = position(pool.len());
                    pool.extend(weights);
                }
            }
            self.spans[r] = [start, position(self.nodes.len())];
            if indexed {
                touched.extend_from_slice(&self.nodes[self.range(r)]);
            }
            rows.push(r);
        }
        if self.holes * HOLE_FRACTION > self.nodes.len() - self.holes {
            return Some(self.compact(node_count));
        }
        if let Some(mut index) = self.by_node.take() {
            touched.sort_unstable();
            touched.dedup();
            index.reindex(self, &rows, &touched);
            if index.holes * HOLE_FRACTION > index.entries.len() - index.holes {
                index = Transposed::of_rows(&self.spans, &self.nodes, node_count, |_| true);
            }
            self.by_node = Some(index);
        }
        None
    }

    /// Lays the rows out again in row order without holes, and builds the transposed index
    /// afresh if one is kept. Returns the old position of every entry, in the new order.
    fn compact(&mut self, node_count: usize) -> Vec<u32> {
        let order: Vec<u32> = (0..self.spans.len())
            .flat_map(|r| self.range(r).map(position))
            .collect();
        self.nodes = order.iter().map(|&e| self.nodes[e as usize]).collect();
        match &mut self.weights {
            Weights::Entries(w) => *w = order.iter().map(|&e| w[e as usize]).collect(),
            Weights::Shared {
                pool,
                start: blocks,
            } => {
                // Keep the blocks some row still reads, each once, shared as before (a
                // block is its start and length: an empty row's start can be a later row's).
                let mut kept = Vec::new();
                let mut moved: HashMap<(u32, usize), u32> = HashMap::new();
                for (r, at) in blocks.iter_mut().enumerate() {
                    let len = range(self.spans[r]).len();
                    *at = *moved.entry((*at, len)).or_insert_with(|| {
                        let new = position(kept.len());
                        kept.extend_from_slice(&pool[*at as usize..*at as usize + len]);
                        new
                    });
                }
                if kept.len() == order.len() {
                    // No block is shared any more: the pool is the entries in row order.
                    self.weights = Weights::Entries(kept);
                } else {
                    *pool = kept;
                }
            }
        }
        let mut start = 0;
        for span in &mut self.spans {
            let end = start + span[1] - span[0];
            *span = [start, end];
            start = end;
        }
        self.holes = 0;
        if self.by_node.is_some() {
            self.by_node = Some(Transposed::of_rows(
                &self.spans,
                &self.nodes,
                node_count,
                |_| true,
            ));
        }
        order
    }

    /// The stencils of `spans` over the entry arrays, with their transposed index.
    fn indexed(
        spans: Vec<[u32; 2]>,
        nodes: Vec<u32>,
        weights: Weights,
        node_count: usize,
    ) -> Stencils {
        let index = Transposed::of_rows(&spans, &nodes, node_count, |_| true);
        Stencils {
            spans,
            nodes,
            weights,
            by_node: Some(index),
            holes: 0,
        }
    }

    /// These stencils without their transposed index.
    pub fn without_index(self) -> Stencils {
        Stencils {
            by_node: None,
            ..self
        }
    }

    /// The transposed index of the rows `keep` selects.
    pub fn transposed_where(&self, node_count: usize, keep: impl Fn(usize) -> bool) -> Transposed {
        Transposed::of_rows(&self.spans, &self.nodes, node_count, keep)
    }

    /// Σ_r T_r g_rJ over the rows r of `index` whose stencil holds node J.
    #[inline]
    pub fn gather_indexed(
        &self,
        index: &Transposed,
        node: usize,
        t: impl Fn(usize) -> crate::Mat3,
    ) -> Vec3 {
        let mut f = [0.0; 3];
        match (index.shift, &self.weights) {
            (Some(shift), Weights::Entries(weights)) => {
                for &e in &index.entries[index.range(node)] {
                    crate::mat3::add_mul_vector(
                        &mut f,
                        &t((e >> shift) as usize),
                        &weights[e as usize],
                    );
                }
            }
            (Some(shift), Weights::Shared { pool, start }) => {
                let within = (1 << shift) - 1;
                for &e in &index.entries[index.range(node)] {
                    let r = (e >> shift) as usize;
                    let g = &pool[(start[r] + (e & within)) as usize];
                    crate::mat3::add_mul_vector(&mut f, &t(r), g);
                }
            }
            (None, Weights::Entries(weights)) => {
                let span = index.range(node);
                for (&r, &e) in index.rows[span.clone()].iter().zip(&index.entries[span]) {
                    crate::mat3::add_mul_vector(&mut f, &t(r as usize), &weights[e as usize]);
                }
            }
            (None, Weights::Shared { pool, start }) => {
                let span = index.range(node);
                for (&r, &e) in index.rows[span.clone()].iter().zip(&index.entries[span]) {
                    let r = r as usize;
                    let g = &pool[(start[r] + e - self.spans[r][0]) as usize];
                    crate::mat3::add_mul_vector(&mut f, &t(r), g);
                }
            }
        }
        Vec3::from(f)
    }

    /// Memory held by the arrays (bytes).
    pub fn bytes(&self) -> usize {
        use std::mem::size_of_val;
        let weights = match &self.weights {
            Weights::Entries(w) => size_of_val(&w[..]),
            Weights::Shared { pool, start } => size_of_val(&pool[..]) + size_of_val(&start[..]),
        };
        size_of_val(&self.spans[..])
            + size_of_val(&self.nodes[..])
            + weights
            + self.by_node.as_ref().map_or(0, Transposed::bytes)
    }

    /// The transposed index (these stencils keep one).
    fn index(&self) -> &Transposed {
        self.by_node
            .as_ref()
            .expect("stencils gathered per node keep their transposed index")
    }

    /// The rows whose stencil holds node J, in increasing order (these stencils keep their
    /// transposed index).
    pub fn rows_using(&self, node: usize) -> impl Iterator<Item = usize> + '_ {
        let index = self.index();
        index.range(node).map(|k| index.row(k))
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.spans.len()
    }

    /// Σ_J a_J ⊗ g_rJ for row r: the gradient of the nodal field `a` at that row.
    #[inline]
    pub fn gradient(&self, row: usize, a: &[Vec3]) -> crate::Mat3 {
        let mut m = crate::Mat3::zeros();
        for (&j, g) in self.row_nodes(row).iter().zip(self.row_weights(row)) {
            m += a[j as usize] * g.transpose();
        }
        m
    }

    /// The gradients of two nodal fields at row r in one pass: (Σ a_J ⊗ g_rJ, Σ b_J ⊗ g_rJ).
    ///
    /// Written over plain column arrays ([`crate::mat3::add_outers`]): the same to the bit as
    /// `ga += a_J gᵀ`, at about four fifths of its instructions.
    #[inline]
    pub fn gradients(&self, row: usize, a: &[Vec3], b: &[Vec3]) -> (crate::Mat3, crate::Mat3) {
        let mut sums = [[[0.0; 3]; 3]; 2];
        for (&j, g) in self.row_nodes(row).iter().zip(self.row_weights(row)) {
            crate::mat3::add_outers(&mut sums, [&a[j as usize], &b[j as usize]], g);
        }
        (
            crate::mat3::columns(&sums[0]),
            crate::mat3::columns(&sums[1]),
        )
    }

    /// Σ_r T_r g_rJ over the rows r whose stencil holds node J: the force that the row tensors
    /// `t(r)` (V P for points) put on node J.
    #[inline]
    pub fn gather(&self, node: usize, t: impl Fn(usize) -> crate::Mat3) -> Vec3 {
        self.gather_indexed(self.index(), node, t)
    }
}

/// Stencil entries on mirror images of nodes, in a symmetric model ([`crate::symmetry`]):
/// row r's entry e weighs the image `images[e]` of node `stencils.nodes[e]`. A row without
/// images is empty; a model without symmetry planes has none of these.
#[derive(Clone, Debug, Default)]
pub struct ImageStencils {
    /// The rows, their nodes and weights, and the transposed index.
    pub stencils: Stencils,
    /// The image of each entry (the planes it reflects across, a bit per axis).
    pub images: Vec<u8>,
}

impl ImageStencils {
    /// The stencils of rows of `(node, image, weight)` entries, for `node_count` nodes.
    pub fn from_rows(rows: &[Vec<(usize, u8, Vec3)>], node_count: usize) -> ImageStencils {
        let direct: Vec<Vec<(usize, Vec3)>> = rows
            .iter()
            .map(|row| row.iter().map(|&(j, _, g)| (j, g)).collect())
            .collect();
        ImageStencils {
            stencils: Stencils::from_rows(&direct, node_count),
            images: rows.iter().flatten().map(|&(_, image, _)| image).collect(),
        }
    }

    /// Row r's entries.
    pub fn row(&self, r: usize) -> Vec<(usize, u8, Vec3)> {
        let s = &self.stencils;
        s.range(r)
            .map(|e| (s.nodes[e] as usize, self.images[e], *s.weight(r, e)))
            .collect()
    }

    /// Swaps in the rows `replaced` (`(row, entries)`, in increasing row order), in place as
    /// [`Stencils::replace_rows`] does.
    pub fn replace_rows<'r>(
        &mut self,
        replaced: impl IntoIterator<Item = (usize, &'r [(usize, u8, Vec3)])>,
        node_count: usize,
    ) {
        let replaced: Vec<(usize, Vec<(usize, Vec3)>)> = replaced
            .into_iter()
            .map(|(r, row)| {
                self.images.extend(row.iter().map(|&(_, image, _)| image));
                (r, row.iter().map(|&(j, _, g)| (j, g)).collect())
            })
            .collect();
        let direct = replaced.iter().map(|(r, row)| (*r, &row[..]));
        if let Some(order) = self.stencils.swap_rows(direct, node_count) {
            self.images = order.iter().map(|&e| self.images[e as usize]).collect();
        }
    }

    /// Adds row r's image terms to the gradients of the positions `x` and velocities `v`:
    /// Σ x_J' ⊗ g_rJ' and Σ v_J' ⊗ g_rJ' over the images J' of its entries, x_J' and v_J' the
    /// mirror images of x_J and v_J across `symmetry`'s planes. Over plain column arrays, as
    /// [`Stencils::gradients`]: the same to the bit as `gx += x_J' gᵀ`.
    #[inline]
    pub fn add_gradients(
        &self,
        row: usize,
        (x, v): (&[Vec3], &[Vec3]),
        symmetry: &Symmetry,
        (gx, gv): (&mut crate::Mat3, &mut crate::Mat3),
    ) {
        let s = &self.stencils;
        let mut sums = [crate::mat3::to_columns(gx), crate::mat3::to_columns(gv)];
        let entries = s.row_nodes(row).iter().zip(s.row_weights(row));
        for ((&j, g), &image) in entries.zip(&self.images[s.range(row)]) {
            let j = j as usize;
            let images = [&symmetry.point(image, x[j]), &Symmetry::vector(image, v[j])];
            crate::mat3::add_outers(&mut sums, images, g);
        }
        *gx = crate::mat3::columns(&sums[0]);
        *gv = crate::mat3::columns(&sums[1]);
    }

    /// Σ_r M T_r g_rJ' over the entries on images J' of node J: the force that the row tensors
    /// `t(r)` put on the images, taken back to J.
    #[inline]
    pub fn gather(&self, node: usize, t: impl Fn(usize) -> crate::Mat3) -> Vec3 {
        let s = &self.stencils;
        let index = s.index();
        let mut f = Vec3::zeros();
        for k in index.range(node) {
            let row = index.row(k);
            let e = index.entries[k] as usize;
            f += Symmetry::vector(self.images[e], t(row) * s.weight(row, e));
        }
        f
    }

    /// Memory held by the arrays (bytes).
    pub fn bytes(&self) -> usize {
        self.stencils.bytes() + self.images.len()
    }
}

/// Patterns of vectors met again within a tolerance: a coarse key (each component to a
/// millionth of the pattern's largest, and the pattern's length) picks the candidates, and the
/// tolerance, a fraction of that largest component, decides between them. The first pattern
/// added stands for every later one that agrees with it.
#[derive(Debug)]
pub(super) struct Patterns<T> {
    candidates: HashMap<Vec<i64>, Vec<T>>,
}

impl<T> Default for Patterns<T> {
    fn default() -> Patterns<T> {
        Patterns {
            candidates: HashMap::new(),
        }
    }
}

impl<T: Copy> Patterns<T> {
    /// The pattern added before (each one's vectors given by `stored`) that agrees with
    /// `pattern` entry for entry within `tolerance` of `pattern`'s largest component, or the
    /// key under which to [`add`](Self::add) `pattern` as a new one.
    pub(super) fn find<'s>(
        &self,
        pattern: &[Vec3],
        tolerance: f64,
        stored: impl Fn(T) -> &'s [Vec3],
    ) -> Result<T, Vec<i64>> {
        let scale = pattern.iter().map(|v| v.amax()).fold(0.0, f64::max);
        let key: Vec<i64> = pattern
            .iter()
            .flat_map(|v| v.iter().map(|&c| (c / scale * 1e6).round() as i64))
            .chain([pattern.len() as i64])
            .collect();
        let same = self.candidates.get(&key).and_then(|bucket| {
            // A candidate has the pattern's length: the key holds it.
            bucket.iter().copied().find(|&candidate| {
                stored(candidate)
                    .iter()
                    .zip(pattern)
                    .all(|(a, b)| (a - b).amax() <= tolerance * scale)
            })
        });
        same.ok_or(key)
    }

    /// Adds a pattern, by the key [`find`](Self::find) gave for it.
    pub(super) fn add(&mut self, key: Vec<i64>, value: T) {
        self.candidates.entry(key).or_default().push(value);
    }
}

/// Rows whose weights agree to this fraction of their largest share them
/// ([`Stencils::share_equal_weights`]; the RK octant rows of a state built with R > 0). On the
/// rk Taylor bar the rows are 1,040 distinct weight patterns at 10⁻¹³, 10⁻¹² and 10⁻¹⁰ alike,
/// and 16,954 at 10⁻¹⁴, where the round-off of the kernels' moment solves already parts rows
/// of congruent neighbourhoods: the tolerance sits at the round-off of the weights, and a row
/// takes weights that differ from its own by no more than that.
pub const SHARED_WEIGHT_TOLERANCE: f64 = 1e-13;

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic stream of numbers in [0, 1) for the replacement tests.
    fn stream(seed: u64) -> impl FnMut() -> f64 {
        let mut state = seed;
        move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// A row of up to 12 entries on distinct nodes, some of them with an image.
    fn random_row(next: &mut impl FnMut() -> f64, nodes: usize) -> Vec<(usize, u8, Vec3)> {
        let mut row: Vec<(usize, u8, Vec3)> = Vec::new();
        for _ in 0..(next() * 13.0) as usize {
            let j = (next() * nodes as f64) as usize;
            let image = if next() < 0.3 { 1 } else { 0 };
            if !row.iter().any(|e| (e.0, e.1) == (j, image)) {
                row.push((j, image, Vec3::new(next() - 0.5, next(), -next())));
            }
        }
        row
    }

    /// Rows replaced in place, again and again, through re-indexing and compaction, hold the
    /// rows and gather the forces of stencils built afresh from the same rows, to the bit:
    /// every node's rows stay in increasing order.
    #[test]
    fn replaced_rows_gather_as_a_fresh_build_does() {
        let (rows, nodes) = (300, 60);
        let mut next = stream(7);
        let mut current: Vec<Vec<(usize, u8, Vec3)>> =
            (0..rows).map(|_| random_row(&mut next, nodes)).collect();
        let direct = |rows: &[Vec<(usize, u8, Vec3)>]| -> Vec<Vec<(usize, Vec3)>> {
            rows.iter()
                .map(|r| r.iter().map(|&(j, _, g)| (j, g)).collect())
                .collect()
        };
        let mut stencils = Stencils::from_rows(&direct(&current), nodes);
        let mut images = ImageStencils::from_rows(&current, nodes);
        let tensor = |r: usize| {
            let a = r as f64;
            crate::Mat3::new(
                1.0 + a,
                0.3,
                -a,
                0.7 * a,
                2.0,
                0.1,
                -0.2,
                a.sqrt(),
                1.0 / (1.0 + a),
            )
        };
        let mut compactions = 0;
        for _ in 0..40 {
            let chosen: Vec<usize> = (0..rows).filter(|_| next() < 0.08).collect();
            for &r in &chosen {
                current[r] = random_row(&mut next, nodes);
            }
            let holes = stencils.holes;
            let fresh_direct = direct(&current);
            stencils.replace_rows(chosen.iter().map(|&r| (r, &fresh_direct[r][..])), nodes);
            images.replace_rows(chosen.iter().map(|&r| (r, &current[r][..])), nodes);
            if stencils.holes < holes {
                compactions += 1;
            }
            let fresh = Stencils::from_rows(&fresh_direct, nodes);
            let fresh_images = ImageStencils::from_rows(&current, nodes);
            for r in 0..rows {
                assert!(stencils.row(r).eq(fresh.row(r)));
                assert_eq!(images.row(r), fresh_images.row(r));
            }
            for j in 0..nodes {
                assert!(stencils.rows_using(j).eq(fresh.rows_using(j)));
                assert_eq!(stencils.gather(j, tensor), fresh.gather(j, tensor));
                assert_eq!(images.gather(j, tensor), fresh_images.gather(j, tensor));
            }
            assert!(stencils.holes * HOLE_FRACTION <= stencils.nodes.len() - stencils.holes);
        }
        assert!(compactions > 0, "the test should reach a compaction");
        assert!(
            stencils.holes > 0,
            "the test should end between compactions"
        );
    }

    /// Rows of 8 entries each, laid out in row order, are indexed without storing each
    /// entry's row, and gather what a sum over the rows in increasing order gives, to the bit;
    /// once a row is replaced the index stores its rows and still gathers as a fresh build.
    /// Rows of other lengths keep their rows.
    #[test]
    fn uniform_rows_are_indexed_without_their_rows() {
        let (rows, nodes) = (200, 40);
        let mut next = stream(11);
        let mut row_of_eight = || -> Vec<(usize, Vec3)> {
            let mut row: Vec<(usize, Vec3)> = Vec::new();
            while row.len() < 8 {
                let j = (next() * nodes as f64) as usize;
                if !row.iter().any(|e| e.0 == j) {
                    row.push((j, Vec3::new(next() - 0.5, next(), -next())));
                }
            }
            row
        };
        let mut current: Vec<Vec<(usize, Vec3)>> = (0..rows).map(|_| row_of_eight()).collect();
        let tensor = |r: usize| crate::Mat3::from_fn(|a, b| 1.0 / (1.0 + (r + 3 * a + b) as f64));
        let by_rows = |rows: &[Vec<(usize, Vec3)>], j: usize| {
            let mut f = Vec3::zeros();
            for (r, row) in rows.iter().enumerate() {
                for &(k, g) in row {
                    if k == j {
                        f += tensor(r) * g;
                    }
                }
            }
            f
        };
        let mut stencils = Stencils::from_rows(&current, nodes);
        let index = stencils.index();
        assert_eq!(index.shift, Some(3));
        assert!(index.rows.is_empty() && !index.entries.is_empty());
        for j in 0..nodes {
            assert_eq!(stencils.gather(j, tensor), by_rows(&current, j));
        }
        current[17] = row_of_eight();
        stencils.replace_rows([(17, &current[17][..])], nodes);
        let index = stencils.index();
        assert_eq!(index.shift, None);
        assert_eq!(index.rows.len(), index.entries.len());
        let fresh = Stencils::from_rows(&current, nodes);
        assert_eq!(fresh.index().shift, Some(3));
        for j in 0..nodes {
            assert!(stencils.rows_using(j).eq(fresh.rows_using(j)));
            assert_eq!(stencils.gather(j, tensor), fresh.gather(j, tensor));
            assert_eq!(stencils.gather(j, tensor), by_rows(&current, j));
        }
        current[5].pop();
        assert_eq!(Stencils::from_rows(&current, nodes).index().shift, None);
    }

    /// `count` rows of `length` random weights.
    fn weight_patterns(
        next: &mut impl FnMut() -> f64,
        count: usize,
        length: usize,
    ) -> Vec<Vec<Vec3>> {
        (0..count)
            .map(|_| {
                (0..length)
                    .map(|_| Vec3::new(next() - 0.5, next(), -next()))
                    .collect()
            })
            .collect()
    }

    /// Rows that share their weights read, gradient and gather what the same rows with a
    /// weight per entry do, to the bit, in the uniform layout and after rows of other lengths
    /// have replaced some of them, through compactions; sharing a few blocks takes less memory.
    #[test]
    fn shared_weights_act_as_weights_per_entry() {
        let (rows, nodes) = (240, 50);
        let mut next = stream(23);
        let patterns = weight_patterns(&mut next, 5, 8);
        let distinct_nodes = |next: &mut dyn FnMut() -> f64, count: usize| -> Vec<usize> {
            let mut picked = Vec::new();
            while picked.len() < count {
                let j = (next() * nodes as f64) as usize;
                if !picked.contains(&j) {
                    picked.push(j);
                }
            }
            picked
        };
        let blocks: Vec<usize> = (0..rows).map(|r| (r * 7) % patterns.len()).collect();
        let mut current: Vec<Vec<(usize, Vec3)>> = blocks
            .iter()
            .map(|&b| {
                distinct_nodes(&mut next, 8)
                    .into_iter()
                    .zip(patterns[b].clone())
                    .collect()
            })
            .collect();
        let mut shared = Stencils::from_rows(&current, nodes);
        shared.share_equal_weights(0.0);
        let entries = Stencils::from_rows(&current, nodes);
        assert!(2 * shared.bytes() < entries.bytes());
        assert_eq!(shared.index().shift, Some(3));
        let tensor = |r: usize| crate::Mat3::from_fn(|a, b| 1.0 / (1.0 + (r + 3 * a + b) as f64));
        let a: Vec<Vec3> = (0..nodes)
            .map(|j| Vec3::new(j as f64, 1.0, -0.5 * j as f64))
            .collect();
        let b: Vec<Vec3> = (0..nodes).map(|j| Vec3::new(0.1, j as f64, 2.0)).collect();
        let agree = |shared: &Stencils, rows: &[Vec<(usize, Vec3)>]| {
            let fresh = Stencils::from_rows(rows, nodes);
            for r in 0..rows.len() {
                assert!(shared.row(r).eq(fresh.row(r)));
                assert_eq!(shared.gradient(r, &a), fresh.gradient(r, &a));
                assert_eq!(shared.gradients(r, &a, &b), fresh.gradients(r, &a, &b));
            }
            for j in 0..nodes {
                assert!(shared.rows_using(j).eq(fresh.rows_using(j)));
                assert_eq!(shared.gather(j, tensor), fresh.gather(j, tensor));
            }
        };
        agree(&shared, &current);
        let mut compactions = 0;
        for _ in 0..30 {
            let chosen: Vec<usize> = (0..rows).filter(|_| next() < 0.1).collect();
            for &r in &chosen {
                // Empty rows too, as a dead element's octants leave.
                let length = (next() * 24.0) as usize;
                current[r] = distinct_nodes(&mut next, length)
                    .into_iter()
                    .map(|j| (j, Vec3::new(next(), -next(), next() - 0.5)))
                    .collect();
            }
            let holes = shared.holes;
            shared.replace_rows(chosen.iter().map(|&r| (r, &current[r][..])), nodes);
            if shared.holes < holes {
                compactions += 1;
            }
            agree(&shared, &current);
        }
        assert!(compactions > 0, "the test should reach a compaction");
    }

    /// Rows whose weights agree within the tolerance take the first such row's weights and
    /// then gather as rows holding those weights do, to the bit; rows that differ by more
    /// keep their own; the weights held shrink.
    #[test]
    fn rows_of_equal_weights_share_them() {
        let (rows, nodes) = (120, 30);
        let mut next = stream(31);
        let patterns = weight_patterns(&mut next, 3, 12);
        // Every row a pattern, perturbed by round-off (1e-15) or, every tenth row, by 1e-9.
        let mut current: Vec<Vec<(usize, Vec3)>> = Vec::new();
        for r in 0..rows {
            let size = if r % 10 == 9 { 1e-9 } else { 1e-15 };
            let row = patterns[r % 3]
                .iter()
                .enumerate()
                .map(|(k, g)| ((r + 2 * k) % nodes, g * (1.0 + size * (next() - 0.5))))
                .collect();
            current.push(row);
        }
        let mut stencils = Stencils::from_rows(&current, nodes);
        let before = stencils.bytes();
        stencils.share_equal_weights(SHARED_WEIGHT_TOLERANCE);
        assert!(2 * stencils.bytes() < before);
        for r in 0..rows {
            let own: Vec<Vec3> = current[r].iter().map(|e| e.1).collect();
            let held = stencils.row_weights(r);
            let first = stencils.row_weights(r % 3);
            if r % 10 == 9 {
                assert_eq!(held, &own[..], "row {r} differs by more than the tolerance");
            } else {
                assert_eq!(held, first, "row {r} takes the first equal row's weights");
            }
            current[r] = current[r]
                .iter()
                .zip(held)
                .map(|(e, &g)| (e.0, g))
                .collect();
        }
        let fresh = Stencils::from_rows(&current, nodes);
        let tensor = |r: usize| crate::Mat3::from_fn(|a, b| 1.0 / (1.0 + (r + 3 * a + b) as f64));
        for j in 0..nodes {
            assert_eq!(stencils.gather(j, tensor), fresh.gather(j, tensor));
        }
    }

    /// A pattern is found again within its tolerance and not beyond it, and patterns of
    /// other lengths are kept apart.
    #[test]
    fn patterns_are_found_within_their_tolerance_only() {
        let stored = [
            vec![Vec3::new(1.0, 0.5, 0.0)],
            vec![Vec3::new(1.0, 0.5, 0.0), Vec3::zeros()],
        ];
        let by_index = |s: usize| &stored[s][..];
        let mut patterns = Patterns::default();
        for (i, pattern) in stored.iter().enumerate() {
            let key = patterns.find(pattern, 1e-13, by_index).unwrap_err();
            patterns.add(key, i);
        }
        let near = [Vec3::new(1.0 + 5e-14, 0.5, 0.0)];
        assert_eq!(patterns.find(&near, 1e-13, by_index), Ok(0));
        let far = [Vec3::new(1.0 + 5e-13, 0.5, 0.0)];
        assert!(patterns.find(&far, 1e-13, by_index).is_err());
        assert_eq!(patterns.find(&stored[1], 0.0, by_index), Ok(1));
    }
}
