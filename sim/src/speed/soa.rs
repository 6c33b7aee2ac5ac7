//! Per-particle vectors stored by component: x, y and z each in an array of its own. Loops
//! over particles (the kicks, the drift) then load a whole register of one component per
//! instruction and vectorise without shuffling components apart first; loops that look
//! at one particle at a time read its vector with [`Vec3s::get`]. Serialised as a sequence
//! of vectors, the same bytes as a `Vec<Vec3>`, so checkpoints do not change.

use crate::Vec3;

/// Vectors by component; the three arrays always have the same length.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Vec3s {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub z: Vec<f64>,
}

impl Vec3s {
    pub fn new() -> Self {
        Self::default()
    }

    /// `n` zero vectors.
    pub fn zeros(n: usize) -> Self {
        Vec3s {
            x: vec![0.0; n],
            y: vec![0.0; n],
            z: vec![0.0; n],
        }
    }

    pub fn len(&self) -> usize {
        self.view().len()
    }

    pub fn is_empty(&self) -> bool {
        self.view().is_empty()
    }

    #[inline(always)]
    pub fn get(&self, i: usize) -> Vec3 {
        self.view().get(i)
    }

    #[inline(always)]
    pub fn set(&mut self, i: usize, v: Vec3) {
        self.view_mut().set(i, v)
    }

    /// `self[i] += v`, component by component (the same sums as `Vec3`'s `+=`).
    #[inline(always)]
    pub fn add(&mut self, i: usize, v: Vec3) {
        self.view_mut().add(i, v)
    }

    /// `self[i] -= v`, component by component.
    #[inline(always)]
    pub fn sub(&mut self, i: usize, v: Vec3) {
        self.view_mut().sub(i, v)
    }

    pub fn push(&mut self, v: Vec3) {
        self.x.push(v.x);
        self.y.push(v.y);
        self.z.push(v.z);
    }

    pub fn clear(&mut self) {
        self.x.clear();
        self.y.clear();
        self.z.clear();
    }

    pub fn truncate(&mut self, n: usize) {
        self.x.truncate(n);
        self.y.truncate(n);
        self.z.truncate(n);
    }

    /// Sets every vector to zero.
    pub fn fill_zero(&mut self) {
        self.x.fill(0.0);
        self.y.fill(0.0);
        self.z.fill(0.0);
    }

    /// Makes this a copy of `other`, reusing the arrays.
    pub fn copy_from(&mut self, other: &Vec3s) {
        for (d, s) in [
            (&mut self.x, &other.x),
            (&mut self.y, &other.y),
            (&mut self.z, &other.z),
        ] {
            d.clear();
            d.extend_from_slice(s);
        }
    }

    pub fn iter(&self) -> impl ExactSizeIterator<Item = Vec3> + '_ {
        (0..self.len()).map(|i| self.get(i))
    }

    pub fn to_vec(&self) -> Vec<Vec3> {
        self.iter().collect()
    }

    /// Index k of the result holds vector `order[k]`.
    pub fn permuted(&self, order: &[u32]) -> Vec3s {
        order.iter().map(|&o| self.get(o as usize)).collect()
    }

    /// Moves vector `from` to index `to`.
    #[inline]
    pub fn copy_within(&mut self, from: usize, to: usize) {
        self.x[to] = self.x[from];
        self.y[to] = self.y[from];
        self.z[to] = self.z[from];
    }

    /// A view of all of it, read-only.
    pub fn view(&self) -> Vec3sRef<'_> {
        Vec3sRef {
            x: &self.x,
            y: &self.y,
            z: &self.z,
        }
    }

    /// A view of all of it, writable.
    pub fn view_mut(&mut self) -> Vec3sMut<'_> {
        Vec3sMut {
            x: &mut self.x,
            y: &mut self.y,
            z: &mut self.z,
        }
    }
}

impl FromIterator<Vec3> for Vec3s {
    fn from_iter<I: IntoIterator<Item = Vec3>>(it: I) -> Self {
        let mut out = Vec3s::new();
        for v in it {
            out.push(v);
        }
        out
    }
}

impl From<&[Vec3]> for Vec3s {
    fn from(v: &[Vec3]) -> Self {
        v.iter().copied().collect()
    }
}

impl serde::Serialize for Vec3s {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(self.iter())
    }
}

impl<'de> serde::Deserialize<'de> for Vec3s {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = Vec::<Vec3>::deserialize(d)?;
        Ok(Vec3s::from(&v[..]))
    }
}

/// A read-only view of some consecutive vectors.
#[derive(Debug, Clone, Copy)]
pub struct Vec3sRef<'a> {
    pub x: &'a [f64],
    pub y: &'a [f64],
    pub z: &'a [f64],
}

impl<'a> Vec3sRef<'a> {
    /// No vectors.
    pub const EMPTY: Vec3sRef<'static> = Vec3sRef {
        x: &[],
        y: &[],
        z: &[],
    };

    pub fn len(&self) -> usize {
        self.x.len()
    }

    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    #[inline(always)]
    pub fn get(&self, i: usize) -> Vec3 {
        Vec3::new(self.x[i], self.y[i], self.z[i])
    }

    /// The first `n` vectors. A loop that takes its views cut to one `n` lets the
    /// compiler see that the three arrays are as long, so an index is checked once for
    /// all three components instead of three times.
    #[inline(always)]
    pub fn cut(&self, n: usize) -> Vec3sRef<'a> {
        self.range(0, n)
    }

    /// The `len` vectors from `from` on.
    #[inline(always)]
    pub fn range(&self, from: usize, len: usize) -> Vec3sRef<'a> {
        Vec3sRef {
            x: &self.x[from..from + len],
            y: &self.y[from..from + len],
            z: &self.z[from..from + len],
        }
    }
}

/// The first `n` values of `v`, which keeps the rest.
pub fn take_front<'a, T>(v: &mut &'a mut [T], n: usize) -> &'a mut [T] {
    let (head, rest) = std::mem::take(v).split_at_mut(n);
    *v = rest;
    head
}

/// A writable view of some consecutive vectors.
#[derive(Debug)]
pub struct Vec3sMut<'a> {
    pub x: &'a mut [f64],
    pub y: &'a mut [f64],
    pub z: &'a mut [f64],
}

impl<'a> Vec3sMut<'a> {
    pub fn len(&self) -> usize {
        self.as_ref().len()
    }

    pub fn is_empty(&self) -> bool {
        self.as_ref().is_empty()
    }

    #[inline(always)]
    pub fn get(&self, i: usize) -> Vec3 {
        self.as_ref().get(i)
    }

    #[inline(always)]
    pub fn set(&mut self, i: usize, v: Vec3) {
        self.x[i] = v.x;
        self.y[i] = v.y;
        self.z[i] = v.z;
    }

    /// `self[i] += v`, component by component.
    #[inline(always)]
    pub fn add(&mut self, i: usize, v: Vec3) {
        self.x[i] += v.x;
        self.y[i] += v.y;
        self.z[i] += v.z;
    }

    /// `self[i] -= v`, component by component.
    #[inline(always)]
    pub fn sub(&mut self, i: usize, v: Vec3) {
        self.x[i] -= v.x;
        self.y[i] -= v.y;
        self.z[i] -= v.z;
    }

    /// The first `n` vectors, writable, for a shorter time (see [`Vec3sRef::cut`]).
    #[inline(always)]
    pub fn cut(&mut self, n: usize) -> Vec3sMut<'_> {
        Vec3sMut {
            x: &mut self.x[..n],
            y: &mut self.y[..n],
            z: &mut self.z[..n],
        }
    }

    /// The first `n` vectors, for as long as these; `self` keeps the rest.
    pub fn take_front(&mut self, n: usize) -> Vec3sMut<'a> {
        Vec3sMut {
            x: take_front(&mut self.x, n),
            y: take_front(&mut self.y, n),
            z: take_front(&mut self.z, n),
        }
    }

    /// The same vectors, writable, for a shorter time.
    pub fn reborrow(&mut self) -> Vec3sMut<'_> {
        Vec3sMut {
            x: self.x,
            y: self.y,
            z: self.z,
        }
    }

    /// The same vectors, read-only, for as long as these.
    #[inline]
    pub fn into_ref(self) -> Vec3sRef<'a> {
        Vec3sRef {
            x: self.x,
            y: self.y,
            z: self.z,
        }
    }

    /// The same vectors, read-only.
    pub fn as_ref(&self) -> Vec3sRef<'_> {
        Vec3sRef {
            x: self.x,
            y: self.y,
            z: self.z,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn serialises_like_a_vec_of_vectors() {
        let v = vec![Vec3::new(1.0, 2.0, 3.0), Vec3::new(-4.0, 5.5, 6.25)];
        let s = Vec3s::from(&v[..]);
        let a = bincode::serialize(&v).expect("vec");
        let b = bincode::serialize(&s).expect("soa");
        assert_eq!(a, b);
        let back: Vec3s = bincode::deserialize(&b).expect("back");
        assert_eq!(back, s);
        assert_eq!(back.get(1), v[1]);
    }

    #[test]
    fn add_and_sub_are_vec3_sums() {
        let mut s = Vec3s::zeros(2);
        let (a, b) = (Vec3::new(0.1, 0.2, 0.3), Vec3::new(1e-17, 3.0, -0.7));
        s.add(1, a);
        s.sub(1, b);
        let mut r = Vec3::zeros();
        r += a;
        r -= b;
        assert_eq!(s.get(1), r);
        assert_eq!(s.get(0), Vec3::zeros());
        assert_eq!(s.permuted(&[1, 0]).get(0), r);
    }
}
