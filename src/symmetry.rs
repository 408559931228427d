//! Symmetric models: a body mirror-symmetric about coordinate planes modelled by one part of
//! it, the other parts being its mirror images (`docs/method.md#symmetry`).
//!
//! A symmetry condition alone (zero normal velocity on the plane) does not make a part behave
//! as the whole: a point on the plane has only its half of the nodal domain, and an RK kernel
//! near the plane sees only the part's nodes. Under a motion symmetric about the planes, the
//! whole body's equations restricted to the part are the part's equations with
//!
//! - at a point on a plane normal to axis a, every tensor integrated over its nodal domain
//!   (F, Ḟ, the sub-cell stress sum) averaged with its mirror image, ½ (A + M A M),
//!   M = 1 − 2 eₐ ⊗ eₐ: the half the part lacks contributes M A M;
//! - RK kernels that reach across a plane covering the mirror images of the part's nodes
//!   (ghosts): an image J' of node J sits at M (X_J − p) + p (p on the plane), carries the
//!   mirrored support M A_J M, and moves as x_J' = M (x_J − p) + p, v_J' = M v_J; the force on
//!   an image goes to J as M f.
//!
//! An image is named by the set of planes it reflects across, a bit per axis (bit a: the plane
//! normal to axis a); a model has at most one plane per axis, so the bits name the planes.

use crate::{Mat3, Vec3};

/// The diagonal of M for each image: −1 along the axes whose bit is set.
const MIRROR_SIGNS: [[f64; 3]; 8] = {
    let mut signs = [[1.0; 3]; 8];
    let mut image = 0;
    while image < 8 {
        let mut axis = 0;
        while axis < 3 {
            if image & (1 << axis) != 0 {
                signs[image][axis] = -1.0;
            }
            axis += 1;
        }
        image += 1;
    }
    signs
};

/// The symmetry planes of a model and the planes each point lies on.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Symmetry {
    /// The coordinate of the plane normal to each axis, where there is one (m).
    pub at: [Option<f64>; 3],
    /// Per point, the planes it lies on, a bit per axis; empty without planes.
    pub on_plane: Vec<u8>,
}

impl Symmetry {
    /// Planes `planes` ((axis, coordinate, the nodes on it)) of a model of `points` points.
    /// At most one plane per axis (checked when the scenario is loaded).
    pub fn new<'a>(
        points: usize,
        planes: impl IntoIterator<Item = (usize, f64, &'a [usize])>,
    ) -> Symmetry {
        let mut symmetry = Symmetry::default();
        for (axis, at, nodes) in planes {
            symmetry.at[axis] = Some(at);
            if symmetry.on_plane.is_empty() {
                symmetry.on_plane = vec![0; points];
            }
            for &i in nodes {
                symmetry.on_plane[i] |= 1 << axis;
            }
        }
        symmetry
    }

    /// Whether the model has no symmetry plane.
    pub fn is_empty(&self) -> bool {
        self.at.iter().all(Option::is_none)
    }

    /// The planes point i lies on (bits per axis; 0 without planes).
    pub fn planes_of(&self, i: usize) -> u8 {
        self.on_plane.get(i).copied().unwrap_or(0)
    }

    /// The image across the planes `image` of the position `x`: M (x − p) + p.
    pub fn point(&self, image: u8, mut x: Vec3) -> Vec3 {
        for axis in 0..3 {
            if image & (1 << axis) != 0 {
                let at = self.at[axis].expect("an image reflects across planes of the model");
                x[axis] = 2.0 * at - x[axis];
            }
        }
        x
    }

    /// The images, across the planes `image`, of the vectors whose components along those
    /// planes' axes change sign: M v.
    ///
    /// A product with the signs of M's diagonal, without a branch: the Λ products of a
    /// symmetric RK model take this for every entry from a row's first image on, where a test
    /// per axis cost two fifths of their instructions. A product with ±1 is exact, so the
    /// result is −vₐ to the bit.
    pub fn vector(image: u8, v: Vec3) -> Vec3 {
        let sign = &MIRROR_SIGNS[usize::from(image & 7)];
        Vec3::new(v.x * sign[0], v.y * sign[1], v.z * sign[2])
    }

    /// M A M for the planes `image`.
    pub fn tensor(image: u8, a: &Mat3) -> Mat3 {
        let sign = &MIRROR_SIGNS[usize::from(image & 7)];
        Mat3::from_fn(|r, c| sign[r] * sign[c] * a[(r, c)])
    }

    /// ½ (A + M A M) for each plane of `planes` in turn: the entries that pair a plane's axis
    /// with another become 0.
    pub fn average(planes: u8, a: &mut Mat3) {
        for axis in 0..3 {
            if planes & (1 << axis) != 0 {
                for other in (0..3).filter(|&o| o != axis) {
                    a[(axis, other)] = 0.0;
                    a[(other, axis)] = 0.0;
                }
            }
        }
    }

    /// The images of a node at `x` that lies on the planes `on` (bits per axis) and whose
    /// kernel reaches `reach` (half-extents per axis): every non-empty set of the model's other
    /// planes that the kernel crosses. (A node on a plane is its own image across it.)
    pub fn images(&self, x: Vec3, reach: Vec3, on: u8) -> impl Iterator<Item = u8> + '_ {
        let crossed: u8 = (0..3)
            .filter(|&a| self.at[a].is_some_and(|at| (x[a] - at).abs() < reach[a]))
            .fold(0, |m, a| m | 1 << a)
            & !on;
        (1..8u8).filter(move |&image| image & !crossed == 0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reflections are involutions, the tensor image is M A M, the average is its mean with A,
    /// a kernel near both planes has the three images it crosses into, and a node on a plane
    /// none across it.
    #[test]
    fn images_reflect_and_average() {
        let s = Symmetry {
            at: [Some(0.0), Some(1.0), None],
            on_plane: Vec::new(),
        };
        let x = Vec3::new(0.2, 0.9, 5.0);
        assert_eq!(s.point(0b011, x), Vec3::new(-0.2, 1.1, 5.0));
        assert!((s.point(0b011, s.point(0b011, x)) - x).norm() < 1e-15);
        let a = Mat3::new(1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0);
        let m = Mat3::from_diagonal(&Vec3::new(-1.0, 1.0, 1.0));
        assert_eq!(Symmetry::tensor(0b001, &a), m * a * m);
        let mut averaged = a;
        Symmetry::average(0b001, &mut averaged);
        assert_eq!(averaged, 0.5 * (a + m * a * m));
        let images: Vec<u8> = s.images(x, Vec3::repeat(0.3), 0).collect();
        assert_eq!(images, vec![0b001, 0b010, 0b011]);
        let far: Vec<u8> = s.images(x, Vec3::repeat(0.15), 0).collect();
        assert_eq!(far, vec![0b010]);
        let on_x: Vec<u8> = s
            .images(Vec3::new(0.0, 0.9, 5.0), Vec3::repeat(0.3), 0b001)
            .collect();
        assert_eq!(
            on_x,
            vec![0b010],
            "a node on a plane is its own image across it"
        );
    }

    /// M v negates exactly the components along the image's axes, to the bit (signed zeros
    /// included), and keeps the others.
    #[test]
    fn vector_images_negate_their_axes_to_the_bit() {
        let v = Vec3::new(0.1 + 0.2, -0.0, 3.0e-300);
        for image in 0..8u8 {
            let m = Symmetry::vector(image, v);
            for axis in 0..3 {
                let expected = if image & (1 << axis) != 0 {
                    -v[axis]
                } else {
                    v[axis]
                };
                assert_eq!(
                    m[axis].to_bits(),
                    expected.to_bits(),
                    "image {image}, axis {axis}"
                );
            }
        }
    }
}
