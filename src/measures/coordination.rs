//! Coordination numbers with a critical centre distance (seed paper §4.1, eq. 14).
//!
//! Two beads are neighbours when their centres are closer than the critical distance (the
//! paper takes 1.73 d_p, the body diagonal of a cube of edge d_p, because vibrated beads
//! that are near will touch soon). Neighbours are found through a hashed cell grid of cell
//! size `critical`, so the cost is O(N) and a far-flung bead costs no memory.
//!
//! `R_CN(n_p)` is the fraction of beads whose CN is greater than `n_p`; its denominator is
//! the beads still in the trough, so pass only those (`N_tot - N_c` of them). `CN50` is the
//! `n_p` at which the piecewise-linear curve through `(n_p, R_CN(n_p))`, `n_p = 0, 1, ...`,
//! first falls to 0.5, and 0 when `R_CN(0) <= 0.5` (half the beads or more have no
//! neighbour).

use std::collections::HashMap;

type Cell = (i64, i64, i64);

fn cell_of(p: &[f64; 3], inv: f64) -> Cell {
    // `as` saturates, so a far or huge coordinate lands in an edge cell instead of panicking.
    (
        (p[0] * inv).floor() as i64,
        (p[1] * inv).floor() as i64,
        (p[2] * inv).floor() as i64,
    )
}

/// Coordination number of each bead: how many other beads have their centre closer than
/// `critical` (m). A bead with a non-finite coordinate has CN 0 and is nobody's neighbour;
/// a non-positive or non-finite `critical` gives all zeros.
pub fn coordination_numbers(pos: &[[f64; 3]], critical: f64) -> Vec<u32> {
    let mut cn = vec![0u32; pos.len()];
    if !(critical.is_finite() && critical > 0.0) {
        return cn;
    }
    let inv = 1.0 / critical;
    let c2 = critical * critical;
    let mut grid: HashMap<Cell, Vec<u32>> = HashMap::new();
    for (i, p) in pos.iter().enumerate() {
        if p.iter().all(|v| v.is_finite()) {
            grid.entry(cell_of(p, inv)).or_default().push(i as u32);
        }
    }
    for (&(cx, cy, cz), members) in &grid {
        // Each unordered pair of cells is visited once: the cell itself, and the 13
        // neighbours that come "after" it in lexicographic order.
        for dx in -1i64..=1 {
            for dy in -1i64..=1 {
                for dz in -1i64..=1 {
                    if (dx, dy, dz) < (0, 0, 0) {
                        continue;
                    }
                    let key = (
                        cx.saturating_add(dx),
                        cy.saturating_add(dy),
                        cz.saturating_add(dz),
                    );
                    if (dx, dy, dz) != (0, 0, 0) && key == (cx, cy, cz) {
                        continue; // saturated at the edge of i64: same cell again
                    }
                    let Some(other) = grid.get(&key) else {
                        continue;
                    };
                    let same = (dx, dy, dz) == (0, 0, 0);
                    for (a_idx, &a) in members.iter().enumerate() {
                        let pa = &pos[a as usize];
                        let start = if same { a_idx + 1 } else { 0 };
                        for &b in &other[start..] {
                            let pb = &pos[b as usize];
                            let d2 = (pa[0] - pb[0]).powi(2)
                                + (pa[1] - pb[1]).powi(2)
                                + (pa[2] - pb[2]).powi(2);
                            if d2 < c2 {
                                cn[a as usize] += 1;
                                cn[b as usize] += 1;
                            }
                        }
                    }
                }
            }
        }
    }
    cn
}

/// Number of beads with each CN: `hist[k]` beads have CN `k`; length `max CN + 1`
/// (empty for no beads).
pub fn cn_histogram(cn: &[u32]) -> Vec<usize> {
    let Some(&max) = cn.iter().max() else {
        return Vec::new();
    };
    let mut hist = vec![0usize; max as usize + 1];
    for &c in cn {
        hist[c as usize] += 1;
    }
    hist
}

/// `R_CN(n_p)`: the fraction of `cn` greater than `n_p` (eq. 14); `None` for no beads.
pub fn r_cn(cn: &[u32], n_p: u32) -> Option<f64> {
    if cn.is_empty() {
        return None;
    }
    Some(cn.iter().filter(|&&c| c > n_p).count() as f64 / cn.len() as f64)
}

/// `R_CN(n_p)` for `n_p = 0 ..= max CN` (the last value is 0).
pub fn r_cn_curve(cn: &[u32]) -> Vec<f64> {
    let hist = cn_histogram(cn);
    let total = cn.len() as f64;
    let mut above = cn.len();
    hist.iter()
        .map(|&h| {
            above -= h;
            above as f64 / total
        })
        .collect()
}

/// `CN50`, by linear interpolation between integer `n_p` (see the module docs);
/// `None` for no beads.
pub fn cn50(cn: &[u32]) -> Option<f64> {
    let curve = r_cn_curve(cn);
    let first = curve.iter().position(|&r| r <= 0.5)?;
    if first == 0 {
        return Some(0.0);
    }
    let (hi, lo) = (curve[first - 1], curve[first]);
    // hi > 0.5 >= lo, so the denominator is positive.
    Some((first - 1) as f64 + (hi - 0.5) / (hi - lo))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lattice(n: usize, d: f64) -> Vec<[f64; 3]> {
        let mut p = Vec::with_capacity(n * n * n);
        for i in 0..n {
            for j in 0..n {
                for k in 0..n {
                    p.push([i as f64 * d, j as f64 * d, k as f64 * d]);
                }
            }
        }
        p
    }

    #[test]
    fn cubic_lattice_at_1_73_d_counts_faces_and_edges_only() {
        // Face neighbours at d (6) and edge ones at sqrt(2) d (12) are inside 1.73 d; the
        // corner ones at sqrt(3) d = 1.7321 d are not, so interior CN = 18, a corner 7.
        let d = 0.5e-3;
        let p = lattice(5, d);
        let cn = coordination_numbers(&p, 1.73 * d);
        let at = |i: usize, j: usize, k: usize| cn[(i * 5 + j) * 5 + k];
        assert_eq!(at(2, 2, 2), 18);
        assert_eq!(at(1, 2, 3), 18);
        assert_eq!(at(0, 0, 0), 3 + 3);
        assert_eq!(at(0, 2, 2), 5 + 8);
        // Just past the body diagonal the corners count too.
        let cn = coordination_numbers(&p, 1.74 * d);
        assert_eq!(cn[(2 * 5 + 2) * 5 + 2], 26);
    }

    #[test]
    fn grid_agrees_with_brute_force() {
        // Pseudo-random beads in a 5 mm box, some negative coordinates.
        let mut s: u64 = 12345;
        let mut next = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let p: Vec<[f64; 3]> = (0..800)
            .map(|_| [next() * 5e-3 - 2e-3, next() * 5e-3, next() * 2e-3 - 1e-3])
            .collect();
        let c = 0.865e-3;
        let cn = coordination_numbers(&p, c);
        for (i, a) in p.iter().enumerate() {
            let brute = p
                .iter()
                .enumerate()
                .filter(|&(j, b)| {
                    j != i
                        && (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)
                            < c * c
                })
                .count();
            assert_eq!(cn[i] as usize, brute, "bead {i}");
        }
    }

    #[test]
    fn large_lattice_is_fast_enough_and_right() {
        // 53³ = 148877 beads: must finish in a test's time; interior CN = 18.
        let d = 0.5e-3;
        let p = lattice(53, d);
        let cn = coordination_numbers(&p, 1.73 * d);
        let interior = (26 * 53 + 26) * 53 + 26;
        assert_eq!(cn[interior], 18);
        let hist = cn_histogram(&cn);
        assert_eq!(hist[18], 51 * 51 * 51);
    }

    #[test]
    fn non_finite_beads_and_bad_critical() {
        let p = [
            [0.0, 0.0, 0.0],
            [f64::NAN, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1e300, 0.0, 0.0],
        ];
        assert_eq!(coordination_numbers(&p, 1.5), vec![1, 0, 1, 0]);
        assert_eq!(coordination_numbers(&p, 0.0), vec![0; 4]);
        assert_eq!(coordination_numbers(&p, f64::NAN), vec![0; 4]);
    }

    #[test]
    fn r_cn_and_cn50_of_a_known_distribution() {
        // 10 beads: CN 0 (1), 1 (1), 2 (3), 3 (3), 4 (2).
        let cn = [0, 1, 2, 2, 2, 3, 3, 3, 4, 4];
        assert_eq!(cn_histogram(&cn), vec![1, 1, 3, 3, 2]);
        let curve = r_cn_curve(&cn);
        let expected = [0.9, 0.8, 0.5, 0.2, 0.0];
        for (a, b) in curve.iter().zip(expected) {
            assert!((a - b).abs() < 1e-12, "{curve:?}");
        }
        assert_eq!(r_cn(&cn, 1), Some(0.8));
        // R_CN(2) = 0.5 exactly: CN50 = 2.
        assert!((cn50(&cn).expect("beads") - 2.0).abs() < 1e-12);
        // CN 1 (2), 3 (8): R(0) = 1, R(1) = 0.8, R(2) = 0.8, R(3) = 0: 0.5 falls between
        // n_p = 2 and 3 at 2 + 0.3 / 0.8 = 2.375.
        let cn = [1, 1, 3, 3, 3, 3, 3, 3, 3, 3];
        assert!((cn50(&cn).expect("beads") - 2.375).abs() < 1e-12);
        // Mostly isolated beads: CN50 = 0.
        assert_eq!(cn50(&[0, 0, 0, 5]), Some(0.0));
        assert_eq!(cn50(&[]), None);
        assert_eq!(r_cn(&[], 0), None);
    }
}
