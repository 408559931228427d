//! The map between RK coefficients and nodal values (the "full transformation method").
//!
//! RK shape functions are not interpolating: the motion at node I is u_I = Σ_J Λ_IJ d_J with
//! Λ_IJ = φ_J(X_I) (fixed in time: the kernel is Lagrangian), d the RK coefficients. Stencils
//! act on coefficients (F_I = Σ_J d_J ⊗ g_IJ) and give coefficient forces f_d = Σ_I V_I P_I g_IJ.
//! The mass is lumped on nodal values (mass lumped on coefficients gives wrong low
//! frequencies, `docs/decisions.md#small-strain-study`), so the explicit update runs on nodal
//! values:
//!
//! M ü = f_u,   f_u = Λ⁻ᵀ f_d   (the same power: f_d · ḋ = f_u · u̇),   ḋ = Λ⁻¹ u̇.
//!
//! Essential conditions, walls and the kinetic energy act on nodal values, where they are
//! exact; the recording shows nodal positions. Each step solves Λᵀ f_u = f_d and Λ ḋ = u̇.
//! Nodes with R = 0 have identity rows, so both solves reduce to the nodes with R > 0
//! ([`NodalMap`]).
//!
//! # Solver
//!
//! Λ is sparse (a row per node, its kernel neighbours), not symmetric near boundaries, and
//! close to the identity: its diagonal φ_I(X_I) carries most of each row. BiCGSTAB (van der
//! Vorst, SIAM J. Sci. Stat. Comput. 13 (1992) 631–644) with a Jacobi preconditioner, started
//! from the previous step's solution. The three components are solved at once with their own
//! scalars. The tolerance is ‖r‖∞ ≤ 1e-12 ‖b‖∞, which the 1e-10 patch tests need
//! (`docs/decisions.md#nodal-value-solves`). Every reduction is a fixed-chunk sum, so the
//! iterates, and the number of iterations, are the same for any number of threads.

use rayon::prelude::*;

use crate::symmetry::Symmetry;
use crate::Vec3;

/// Relative residual ‖r‖∞ / ‖b‖∞ at which a solve stops.
pub const TOLERANCE: f64 = 1e-12;

/// Iterations after which a solve gives up.
pub const MAX_ITERATIONS: usize = 200;

/// A solve with Λ or Λᵀ failed.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum NotConverged {
    /// It did not reach the tolerance.
    #[error("RK nodal-value solve did not converge in {iterations} iterations (relative residual {residual:.2e}, largest at node {node})")]
    Stalled {
        /// Iterations taken.
        iterations: usize,
        /// ‖r‖∞ / ‖b‖∞ at the end.
        residual: f64,
        /// The node with the largest residual.
        node: usize,
    },
    /// The right-hand side, the start value or an iterate is not finite.
    #[error(
        "RK nodal-value solve met a non-finite value at node {node} after {iterations} iterations"
    )]
    NonFinite {
        /// Iterations taken.
        iterations: usize,
        /// The first node with a non-finite value.
        node: usize,
    },
}

/// A sparse matrix in CSR form acting on vector fields. In a symmetric model an entry may
/// act on the mirror image of its column's vector ([`crate::symmetry`]): then `images` holds
/// each entry's image (0: the vector itself); it is empty when no entry has one.
#[derive(Clone, Debug, Default)]
struct Csr {
    offsets: Vec<usize>,
    columns: Vec<u32>,
    values: Vec<f64>,
    images: Vec<u8>,
    /// Per row, the first entry with an image (the row's end if none), with `images`: the
    /// entries before it are summed without the image's signs (a product with +1 is exact,
    /// so the sum is the same to the bit). A row of Λ lists its direct entries first.
    first_image: Vec<usize>,
}

impl Csr {
    fn from_rows(rows: &[Vec<(usize, u8, f64)>]) -> Csr {
        let mut csr = Csr {
            offsets: vec![0],
            ..Csr::default()
        };
        for row in rows {
            for &(j, image, v) in row {
                csr.columns.push(j as u32);
                csr.values.push(v);
                csr.images.push(image);
            }
            csr.offsets.push(csr.columns.len());
        }
        if csr.images.iter().all(|&image| image == 0) {
            csr.images = Vec::new();
        } else {
            csr.first_image = csr
                .offsets
                .windows(2)
                .map(|row| {
                    (row[0]..row[1])
                        .find(|&e| csr.images[e] != 0)
                        .unwrap_or(row[1])
                })
                .collect();
        }
        csr
    }

    fn transpose(&self, columns: usize) -> Csr {
        let mut rows = vec![Vec::new(); columns];
        for i in 0..self.offsets.len() - 1 {
            for e in self.offsets[i]..self.offsets[i + 1] {
                rows[self.columns[e] as usize].push((i, self.image(e), self.values[e]));
            }
        }
        Csr::from_rows(&rows)
    }

    /// The image entry e acts on.
    fn image(&self, e: usize) -> u8 {
        self.images.get(e).copied().unwrap_or(0)
    }

    /// out = A x.
    fn multiply(&self, x: &[Vec3], out: &mut [Vec3]) {
        out.par_chunks_mut(CHUNK)
            .enumerate()
            .for_each(|(c, oc)| multiply_chunk(self, x, c * CHUNK, oc));
    }

    fn bytes(&self) -> usize {
        self.offsets.len() * 8
            + self.columns.len() * 4
            + self.values.len() * 8
            + self.images.len()
            + self.first_image.len() * 8
    }
}

/// Λ split by its identity rows. A node with R = 0 has the identity row (u_K = d_K), so with
/// A the nodes whose rows are not the identity (the active ones) and F the rest,
///
/// Λ d = u:    d_F = u_F,   Λ_AA d_A = u_A − Λ_AF u_F;
/// Λᵀ f = g:   Λ_AAᵀ f_A = g_A,   f_F = g_F − Λ_AFᵀ f_A
///
/// (no identity row has an entry in an active column). The iterative solves run over the
/// active nodes only, so a coupled model pays for its converted region, not for the body.
#[derive(Clone, Debug)]
pub struct NodalMap {
    /// The active nodes, in increasing order.
    active: Vec<u32>,
    /// Λ_AA and its transpose, in local (active) indices.
    inner: Csr,
    inner_t: Csr,
    /// Λ_AF: the active rows' entries in inactive columns (global column indices).
    outer: Csr,
    /// The Jacobi preconditioner of Λ_AA, per component (a node's own mirror image adds to
    /// its diagonal with the image's sign).
    inverse_diagonal: Vec<Vec3>,
}

impl NodalMap {
    /// The map of the rows Λ_I = [(J, φ_J(X_I))] (see [`crate::rk::nodal_values`]) and, in a
    /// symmetric model, their entries (J, image, φ_J'(X_I)) on mirror images of nodes (`images`:
    /// a row per node, or none at all).
    pub fn new(rows: &[Vec<(usize, f64)>], images: &[Vec<(usize, u8, f64)>]) -> NodalMap {
        let no_images: &[(usize, u8, f64)] = &[];
        let images_of = |i: usize| images.get(i).map_or(no_images, |r| &r[..]);
        let is_identity = |i: usize, row: &[(usize, f64)]| row == [(i, 1.0)];
        let mut local = vec![u32::MAX; rows.len()];
        let mut active = Vec::new();
        for (i, row) in rows.iter().enumerate() {
            if !is_identity(i, row) || !images_of(i).is_empty() {
                local[i] = active.len() as u32;
                active.push(i as u32);
            }
        }
        let mut inner = Vec::with_capacity(active.len());
        let mut outer = Vec::with_capacity(active.len());
        for &i in &active {
            let entries = rows[i as usize]
                .iter()
                .map(|&(j, v)| (j, 0, v))
                .chain(images_of(i as usize).iter().copied());
            let (a, f): (Vec<_>, Vec<_>) = entries.partition(|&(j, _, _)| local[j] != u32::MAX);
            inner.push(
                a.into_iter()
                    .map(|(j, image, v)| (local[j] as usize, image, v))
                    .collect::<Vec<_>>(),
            );
            outer.push(f);
        }
        let inverse_diagonal = inner
            .iter()
            .enumerate()
            .map(|(i, row)| {
                let d = row
                    .iter()
                    .filter(|(j, _, _)| *j == i)
                    .fold(Vec3::zeros(), |d, &(_, image, v)| {
                        d + Symmetry::vector(image, Vec3::repeat(v))
                    });
                d.map(|d| if d != 0.0 { 1.0 / d } else { 1.0 })
            })
            .collect();
        let inner = Csr::from_rows(&inner);
        NodalMap {
            inner_t: inner.transpose(active.len()),
            inner,
            outer: Csr::from_rows(&outer),
            active,
            inverse_diagonal,
        }
    }

    /// The number of nodes whose row is not the identity.
    pub fn active(&self) -> usize {
        self.active.len()
    }

    /// Memory held (bytes).
    pub fn bytes(&self) -> usize {
        self.active.len() * 4
            + self.inner.bytes()
            + self.inner_t.bytes()
            + self.outer.bytes()
            + self.inverse_diagonal.len() * 24
    }

    /// The active entries of a nodal field.
    fn gather(&self, a: &[Vec3]) -> Vec<Vec3> {
        self.active.par_iter().map(|&i| a[i as usize]).collect()
    }

    /// u = Λ d.
    pub fn apply(&self, d: &[Vec3], u: &mut [Vec3]) {
        u.copy_from_slice(d);
        let mut inner = vec![Vec3::zeros(); self.active.len()];
        self.inner.multiply(&self.gather(d), &mut inner);
        let mut outer = vec![Vec3::zeros(); self.active.len()];
        self.outer.multiply(d, &mut outer);
        for (k, &i) in self.active.iter().enumerate() {
            u[i as usize] = inner[k] + outer[k];
        }
    }

    /// f_d = Λᵀ f_u.
    pub fn apply_transposed(&self, f_u: &[Vec3], f_d: &mut [Vec3]) {
        f_d.copy_from_slice(f_u);
        let active = self.gather(f_u);
        let mut inner = vec![Vec3::zeros(); self.active.len()];
        self.inner_t.multiply(&active, &mut inner);
        for (k, &i) in self.active.iter().enumerate() {
            f_d[i as usize] = inner[k];
        }
        self.scatter_outer(&active, 1.0, f_d);
    }

    /// out_J += sign Σ_A Λ_AJ f_A over the inactive columns J (in row order: deterministic).
    fn scatter_outer(&self, f_active: &[Vec3], sign: f64, out: &mut [Vec3]) {
        let outer = &self.outer;
        for (k, f) in f_active.iter().enumerate() {
            for e in outer.offsets[k]..outer.offsets[k + 1] {
                let image = outer.image(e);
                out[outer.columns[e] as usize] +=
                    Symmetry::vector(image, f * (sign * outer.values[e]));
            }
        }
    }

    /// Solves Λ d = u for d, starting from the d given; returns the iterations taken.
    pub fn solve(&self, u: &[Vec3], d: &mut [Vec3]) -> Result<usize, NotConverged> {
        finite_input(u)?;
        let mut b = vec![Vec3::zeros(); self.active.len()];
        self.outer.multiply(u, &mut b);
        b.par_iter_mut()
            .zip(&self.active)
            .for_each(|(b, &i)| *b = u[i as usize] - *b);
        let mut x = self.gather(d);
        d.copy_from_slice(u);
        let iterations = bicgstab(&self.inner, &self.inverse_diagonal, &b, &mut x)
            .map_err(|e| self.globally(e))?;
        for (k, &i) in self.active.iter().enumerate() {
            d[i as usize] = x[k];
        }
        Ok(iterations)
    }

    /// Solves Λᵀ f_u = f_d for f_u, starting from the f_u given; returns the iterations taken.
    pub fn solve_transposed(&self, f_d: &[Vec3], f_u: &mut [Vec3]) -> Result<usize, NotConverged> {
        finite_input(f_d)?;
        let b = self.gather(f_d);
        let mut x = self.gather(f_u);
        let iterations = bicgstab(&self.inner_t, &self.inverse_diagonal, &b, &mut x)
            .map_err(|e| self.globally(e))?;
        f_u.copy_from_slice(f_d);
        for (k, &i) in self.active.iter().enumerate() {
            f_u[i as usize] = x[k];
        }
        self.scatter_outer(&x, -1.0, f_u);
        Ok(iterations)
    }

    /// A solve's error with its node numbered in the whole model.
    fn globally(&self, error: NotConverged) -> NotConverged {
        let node = |k: usize| self.active[k] as usize;
        match error {
            NotConverged::Stalled {
                iterations,
                residual,
                node: k,
            } => NotConverged::Stalled {
                iterations,
                residual,
                node: node(k),
            },
            NotConverged::NonFinite {
                iterations,
                node: k,
            } => NotConverged::NonFinite {
                iterations,
                node: node(k),
            },
        }
    }
}

/// An error naming the first node of a right-hand side that is not finite.
fn finite_input(b: &[Vec3]) -> Result<(), NotConverged> {
    match first_non_finite(b) {
        Some(node) => Err(NotConverged::NonFinite {
            iterations: 0,
            node,
        }),
        None => Ok(()),
    }
}

/// Nodes per chunk of the fused passes; partial sums are taken per chunk and added in chunk
/// order, so they do not depend on the number of threads.
const CHUNK: usize = 1024;

/// Component-wise max that keeps a NaN (nalgebra's `sup` may drop one).
fn sup(a: Vec3, b: Vec3) -> Vec3 {
    Vec3::from_fn(|i, _| {
        if a[i].is_nan() || b[i].is_nan() {
            f64::NAN
        } else {
            a[i].max(b[i])
        }
    })
}

/// Component-wise largest |a| of a slice (NaN if any entry is NaN).
fn max_abs(a: &[Vec3]) -> Vec3 {
    a.iter().fold(Vec3::zeros(), |m, v| sup(m, v.abs()))
}

/// The first node whose value is not finite.
fn first_non_finite(a: &[Vec3]) -> Option<usize> {
    a.iter().position(|v| !v.iter().all(|c| c.is_finite()))
}

/// Whether every component of a residual norm is finite.
fn finite(m: Vec3) -> bool {
    m.iter().all(|c| c.is_finite())
}

/// Partials of one chunk, added in chunk order.
fn ordered_sum<const K: usize>(partials: Vec<[Vec3; K]>) -> [Vec3; K] {
    partials.into_iter().fold([Vec3::zeros(); K], |mut acc, p| {
        for k in 0..K {
            acc[k] += p[k];
        }
        acc
    })
}

/// a / b component-wise, 0 where b is 0 (a converged component stays put).
fn ratio(a: Vec3, b: Vec3) -> Vec3 {
    Vec3::from_fn(|c, _| if b[c] != 0.0 { a[c] / b[c] } else { 0.0 })
}

/// out = A x over one chunk of rows starting at `first`.
///
/// The entries of a row are walked as slices, zipped, so that only the column's lookup in `x`
/// is bounds-checked; those before the row's first mirror image in a plain loop.
fn multiply_chunk(a: &Csr, x: &[Vec3], first: usize, out: &mut [Vec3]) {
    for (k, o) in out.iter_mut().enumerate() {
        let i = first + k;
        let (start, end) = (a.offsets[i], a.offsets[i + 1]);
        let split = a.first_image.get(i).copied().unwrap_or(end);
        let mut sum = Vec3::zeros();
        for (&j, &value) in a.columns[start..split].iter().zip(&a.values[start..split]) {
            sum += x[j as usize] * value;
        }
        if split < end {
            let mirrored = a.columns[split..end].iter().zip(&a.values[split..end]);
            for ((&j, &value), &image) in mirrored.zip(&a.images[split..end]) {
                sum += Symmetry::vector(image, x[j as usize]) * value;
            }
        }
        *o = sum;
    }
}

/// Jacobi-preconditioned BiCGSTAB for A x = b on the three components at once, in five fused
/// passes over the nodes per iteration.
fn bicgstab(
    a: &Csr,
    inverse_diagonal: &[Vec3],
    b: &[Vec3],
    x: &mut [Vec3],
) -> Result<usize, NotConverged> {
    let n = b.len();
    if let Some(node) = first_non_finite(b).or_else(|| first_non_finite(x)) {
        return Err(NotConverged::NonFinite {
            iterations: 0,
            node,
        });
    }
    let scale = b
        .par_chunks(CHUNK)
        .map(max_abs)
        .reduce(Vec3::zeros, sup)
        .max();
    if scale == 0.0 {
        x.iter_mut().for_each(|v| *v = Vec3::zeros());
        return Ok(0);
    }
    let limit = TOLERANCE * scale;
    // r = b − A x, ρ = (r̂, r) with the shadow residual r̂ = r.
    let mut r = vec![Vec3::zeros(); n];
    let partials: Vec<[Vec3; 2]> = r
        .par_chunks_mut(CHUNK)
        .enumerate()
        .map(|(c, rc)| {
            let first = c * CHUNK;
            multiply_chunk(a, x, first, rc);
            let mut rho = Vec3::zeros();
            for (k, r) in rc.iter_mut().enumerate() {
                *r = b[first + k] - *r;
                rho += r.component_mul(r);
            }
            [rho, max_abs(rc)]
        })
        .collect();
    let r_max = partials.iter().fold(Vec3::zeros(), |m, p| sup(m, p[1]));
    if r_max.max() <= limit {
        return Ok(0);
    }
    let mut rho = ordered_sum(partials.into_iter().map(|p| [p[0]]).collect())[0];
    let shadow = r.clone();
    let mut p = vec![Vec3::zeros(); n];
    let mut v = vec![Vec3::zeros(); n];
    let mut y = vec![Vec3::zeros(); n];
    let mut z = vec![Vec3::zeros(); n];
    let mut t = vec![Vec3::zeros(); n];
    let (mut rho_old, mut alpha, mut omega) =
        (Vec3::repeat(1.0), Vec3::repeat(1.0), Vec3::repeat(1.0));
    let mut residual = r_max.max();
    let mut worst = 0;
    for iteration in 1..=MAX_ITERATIONS {
        // p = r + β (p − ω v), y = D⁻¹ p.
        let beta = ratio(rho, rho_old).component_mul(&ratio(alpha, omega));
        p.par_iter_mut()
            .zip(&mut y)
            .zip(&r)
            .zip(&v)
            .zip(inverse_diagonal)
            .for_each(|((((p, y), r), v), d)| {
                *p = r + beta.component_mul(&(*p - omega.component_mul(v)));
                *y = p.component_mul(d);
            });
        // v = A y, α = ρ / (r̂, v).
        let partials: Vec<[Vec3; 1]> = v
            .par_chunks_mut(CHUNK)
            .enumerate()
            .map(|(c, vc)| {
                let first = c * CHUNK;
                multiply_chunk(a, &y, first, vc);
                [vc.iter()
                    .zip(&shadow[first..])
                    .fold(Vec3::zeros(), |s, (v, h)| s + v.component_mul(h))]
            })
            .collect();
        alpha = ratio(rho, ordered_sum(partials)[0]);
        // x += α y, s = r − α v (kept in r), z = D⁻¹ s.
        let s_max = x
            .par_chunks_mut(CHUNK)
            .zip(r.par_chunks_mut(CHUNK))
            .zip(z.par_chunks_mut(CHUNK))
            .enumerate()
            .map(|(c, ((xc, rc), zc))| {
                let span = c * CHUNK..c * CHUNK + xc.len();
                let mut m = Vec3::zeros();
                let given = y[span.clone()].iter().zip(&v[span.clone()]);
                for ((((x, r), z), (y, v)), d) in xc
                    .iter_mut()
                    .zip(rc.iter_mut())
                    .zip(zc.iter_mut())
                    .zip(given)
                    .zip(&inverse_diagonal[span])
                {
                    *x += alpha.component_mul(y);
                    *r -= alpha.component_mul(v);
                    *z = r.component_mul(d);
                    m = sup(m, r.abs());
                }
                m
            })
            .reduce(Vec3::zeros, sup);
        if !finite(s_max) {
            return Err(non_finite(x, iteration));
        }
        if s_max.max() <= limit {
            return Ok(iteration);
        }
        // t = A z, ω = (t, s) / (t, t).
        let partials: Vec<[Vec3; 2]> = t
            .par_chunks_mut(CHUNK)
            .enumerate()
            .map(|(c, tc)| {
                let first = c * CHUNK;
                multiply_chunk(a, &z, first, tc);
                let (mut ts, mut tt) = (Vec3::zeros(), Vec3::zeros());
                for (k, t) in tc.iter().enumerate() {
                    ts += t.component_mul(&r[first + k]);
                    tt += t.component_mul(t);
                }
                [ts, tt]
            })
            .collect();
        let [ts, tt] = ordered_sum(partials);
        omega = ratio(ts, tt);
        // x += ω z, r = s − ω t, the next ρ = (r̂, r).
        let partials: Vec<([Vec3; 1], Vec3, usize)> = x
            .par_chunks_mut(CHUNK)
            .zip(r.par_chunks_mut(CHUNK))
            .enumerate()
            .map(|(c, (xc, rc))| {
                let first = c * CHUNK;
                let span = first..first + xc.len();
                let (mut rho, mut m, mut at) = (Vec3::zeros(), Vec3::zeros(), first);
                let given = z[span.clone()].iter().zip(&t[span.clone()]);
                for (i, ((x, r), ((z, t), h))) in span.clone().zip(
                    xc.iter_mut()
                        .zip(rc.iter_mut())
                        .zip(given.zip(&shadow[span])),
                ) {
                    *x += omega.component_mul(z);
                    *r -= omega.component_mul(t);
                    rho += r.component_mul(h);
                    if r.amax() > m.max() {
                        at = i;
                    }
                    m = sup(m, r.abs());
                }
                ([rho], m, at)
            })
            .collect();
        let (m, at) = partials.iter().fold((Vec3::zeros(), 0), |(m, at), p| {
            if p.1.max() > m.max() {
                (sup(m, p.1), p.2)
            } else {
                (sup(m, p.1), at)
            }
        });
        if !finite(m) {
            return Err(non_finite(x, iteration));
        }
        residual = m.max();
        worst = at;
        if residual <= limit {
            return Ok(iteration);
        }
        rho_old = rho;
        rho = ordered_sum(partials.into_iter().map(|p| p.0).collect())[0];
    }
    Err(NotConverged::Stalled {
        iterations: MAX_ITERATIONS,
        residual: residual / scale,
        node: worst,
    })
}

/// The error for an iterate that went non-finite (the node of the first bad entry of `x`, or
/// node 0 if only the residual is).
fn non_finite(x: &[Vec3], iterations: usize) -> NotConverged {
    NotConverged::NonFinite {
        iterations,
        node: first_non_finite(x).unwrap_or(0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A distorted 5×5×5-element block and a noise source in [−1, 1).
    fn distorted_block() -> (crate::mesh::Mesh, impl FnMut() -> f64) {
        let h = 0.01;
        let mut mesh = crate::mesh::Mesh::block(Vec3::zeros(), Vec3::repeat(5.0 * h), [5, 5, 5]);
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        let mut noise = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        };
        for x in &mut mesh.nodes {
            *x += Vec3::new(noise(), noise(), noise()) * (0.15 * h);
        }
        (mesh, noise)
    }

    /// ‖product − rhs‖∞ / ‖rhs‖∞.
    fn residual(product: &[Vec3], rhs: &[Vec3]) -> f64 {
        let scale = rhs.iter().map(|v| v.amax()).fold(0.0, f64::max);
        let r = product
            .iter()
            .zip(rhs)
            .map(|(p, b)| (p - b).amax())
            .fold(0.0, f64::max);
        r / scale
    }

    /// With a coupling field (R = 0 for x < 0.02, a ramp, R = 1 for x > 0.035) the solves run
    /// over the nodes with R > 0 only and still invert Λ and Λᵀ of the whole block.
    #[test]
    fn solves_over_the_coupled_nodes_invert_the_whole_map() {
        let (mesh, mut noise) = distorted_block();
        let support = crate::rk::supports(&mesh, crate::rk::DEFAULT_SUPPORT).unwrap();
        let coupling: Vec<f64> = mesh
            .nodes
            .iter()
            .map(|x| ((x.x - 0.02) / 0.015).clamp(0.0, 1.0))
            .collect();
        let rows = crate::rk::nodal_values(&mesh.nodes, &support, Some(&coupling)).unwrap();
        let map = NodalMap::new(&rows, &[]);
        let n = mesh.nodes.len();
        let coupled = coupling.iter().filter(|&&r| r > 0.0).count();
        assert!(coupled > 0 && coupled < n);
        assert_eq!(map.active(), coupled);
        let d: Vec<Vec3> = (0..n)
            .map(|_| Vec3::new(noise(), noise(), noise()))
            .collect();
        let mut u = vec![Vec3::zeros(); n];
        map.apply(&d, &mut u);
        let full = |x: &[Vec3], transposed: bool| -> Vec<Vec3> {
            let mut out = vec![Vec3::zeros(); n];
            for (i, row) in rows.iter().enumerate() {
                for &(j, v) in row {
                    if transposed {
                        out[j] += x[i] * v;
                    } else {
                        out[i] += x[j] * v;
                    }
                }
            }
            out
        };
        assert!(residual(&u, &full(&d, false)) < 1e-15);
        let mut solved = vec![Vec3::zeros(); n];
        map.solve(&u, &mut solved).unwrap();
        let r = residual(&full(&solved, false), &u);
        assert!(r <= TOLERANCE, "Λ solve residual {r:e}");
        let mut f_d = vec![Vec3::zeros(); n];
        map.apply_transposed(&d, &mut f_d);
        assert!(residual(&f_d, &full(&d, true)) < 1e-15);
        let mut f_u = vec![Vec3::zeros(); n];
        map.solve_transposed(&f_d, &mut f_u).unwrap();
        let r = residual(&full(&f_u, true), &f_d);
        assert!(r <= TOLERANCE, "Λᵀ solve residual {r:e}");
    }

    /// Solves with Λ and Λᵀ of a distorted block's RK nodal values, from a cold start, meet
    /// the residual tolerance and recover d (|d| ≤ 1) to 100 times it.
    #[test]
    fn solves_invert_the_map() {
        let (mesh, mut noise) = distorted_block();
        let support = crate::rk::supports(&mesh, crate::rk::DEFAULT_SUPPORT).unwrap();
        let rows = crate::rk::nodal_values(&mesh.nodes, &support, None).unwrap();
        let map = NodalMap::new(&rows, &[]);
        let n = mesh.nodes.len();
        let d: Vec<Vec3> = (0..n)
            .map(|_| Vec3::new(noise(), noise(), noise()))
            .collect();
        let mut u = vec![Vec3::zeros(); n];
        map.apply(&d, &mut u);
        // The promise: a residual below TOLERANCE of the right-hand side, component-wise in
        // the max norm; and, Λ being well conditioned, a solution as close.
        let mut solved = vec![Vec3::zeros(); n];
        let iterations = map.solve(&u, &mut solved).unwrap();
        assert!(iterations > 0);
        let mut product = vec![Vec3::zeros(); n];
        map.apply(&solved, &mut product);
        let r = residual(&product, &u);
        assert!(r <= TOLERANCE, "Λ solve residual {r:e}");
        let err = (0..n)
            .map(|i| (solved[i] - d[i]).amax())
            .fold(0.0, f64::max);
        assert!(err < 100.0 * TOLERANCE, "Λ solve error {err:e}");
        let mut f_d = vec![Vec3::zeros(); n];
        map.apply_transposed(&d, &mut f_d);
        let mut f_u = vec![Vec3::zeros(); n];
        map.solve_transposed(&f_d, &mut f_u).unwrap();
        map.apply_transposed(&f_u, &mut product);
        let r = residual(&product, &f_d);
        assert!(r <= TOLERANCE, "Λᵀ solve residual {r:e}");
        let err = (0..n).map(|i| (f_u[i] - d[i]).amax()).fold(0.0, f64::max);
        assert!(err < 100.0 * TOLERANCE, "Λᵀ solve error {err:e}");
        // A non-finite right-hand side is a typed error naming the node, not a NaN result.
        u[7].y = f64::NAN;
        let err = map.solve(&u, &mut solved).unwrap_err();
        assert_eq!(
            err,
            NotConverged::NonFinite {
                iterations: 0,
                node: 7
            }
        );
    }
}
