//! How the engine's contact passes call the physics: one contact at a time, through a
//! [`Kernel`] that the passes are compiled for (no dynamic dispatch in their loops).
//!
//! Two kinds of kernel exist. [`Generic`] runs whatever parts a [`ContactModel`] was
//! composed of, exactly as the parts define them. A *fused* kernel does the arithmetic
//! of one particular composition in one function, keeping everything in registers
//! instead of passing a [`Contact`] from part to part. Each fused kernel says which
//! composition it stands for and is chosen from its line in [`super::fused::FUSED`]
//! alone; its tests check that it gives the same bits as the parts (so choosing it never
//! changes a result, only the speed). This is LIGGGHTS's habit of compiling each chosen
//! model combination into its own pair style.

use super::{
    Coefficients, Contact, ContactModel, Geometry, History, PartContext, MAX_COEFFICIENTS,
    MAX_HISTORY,
};
use crate::Vec3;

/// What one contact gives its particles.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Output {
    /// Force on i (the opposite acts on j).
    pub force: Vec3,
    pub torque_i: Vec3,
    pub torque_j: Vec3,
    /// Spin resistance (N m) on i and on j.
    pub spin_i: f64,
    pub spin_j: f64,
}

/// Contacts per block.
pub const BLOCK: usize = 64;

/// A block of contacts in struct-of-arrays form: the passes fill it, a kernel runs over
/// it in one loop (independent contacts side by side, which the CPU can overlap and the
/// compiler can vectorise), and the passes read the outputs and history back.
#[derive(Debug, Clone)]
pub struct Block {
    pub len: usize,
    /// Where each contact's results go (the pass's own index).
    pub slot: [u32; BLOCK],
    pub i: [u32; BLOCK],
    pub j: [u32; BLOCK],
    pub is_wall: [bool; BLOCK],
    pub pair: [u32; BLOCK],
    pub n: [[f64; BLOCK]; 3],
    pub overlap: [f64; BLOCK],
    pub r_eff: [f64; BLOCK],
    pub m_eff: [f64; BLOCK],
    pub r_i: [f64; BLOCK],
    pub r_j: [f64; BLOCK],
    pub vn: [f64; BLOCK],
    pub vt: [[f64; BLOCK]; 3],
    /// The pair's coefficients (every part's, at its offset), copied in so that a
    /// kernel's loop reads only arrays.
    pub coef: [[f64; BLOCK]; MAX_COEFFICIENTS],
    /// History slots, in and out.
    pub hist: [[f64; BLOCK]; MAX_HISTORY],
    /// Outputs: force on i, torques on i and j, spin resistance on i and j.
    pub force: [[f64; BLOCK]; 3],
    pub torque_i: [[f64; BLOCK]; 3],
    pub torque_j: [[f64; BLOCK]; 3],
    pub spin_i: [f64; BLOCK],
    pub spin_j: [f64; BLOCK],
    /// History slots in use by the model.
    pub stride: usize,
}

impl Block {
    /// An empty block for a model keeping `stride` history slots.
    pub fn new(stride: usize) -> Box<Self> {
        let z = [0.0; BLOCK];
        Box::new(Block {
            len: 0,
            slot: [0; BLOCK],
            i: [0; BLOCK],
            j: [0; BLOCK],
            is_wall: [false; BLOCK],
            pair: [0; BLOCK],
            n: [z; 3],
            overlap: z,
            r_eff: z,
            m_eff: z,
            r_i: z,
            r_j: z,
            vn: z,
            vt: [z; 3],
            coef: [z; MAX_COEFFICIENTS],
            hist: [z; MAX_HISTORY],
            force: [z; 3],
            torque_i: [z; 3],
            torque_j: [z; 3],
            spin_i: z,
            spin_j: z,
            stride: stride.min(MAX_HISTORY),
        })
    }

    pub fn is_full(&self) -> bool {
        self.len == BLOCK
    }

    /// Adds a contact; the caller runs the kernel when the block is full.
    #[inline(always)]
    pub fn push(&mut self, slot: u32, g: &Geometry, k: &Coefficients, history: &History) {
        let q = self.len;
        self.slot[q] = slot;
        self.i[q] = g.i;
        self.j[q] = g.j;
        self.is_wall[q] = g.is_wall;
        self.pair[q] = g.pair;
        self.n[0][q] = g.n.x;
        self.n[1][q] = g.n.y;
        self.n[2][q] = g.n.z;
        self.overlap[q] = g.overlap;
        self.r_eff[q] = g.r_eff;
        self.m_eff[q] = g.m_eff;
        self.r_i[q] = g.r_i;
        self.r_j[q] = g.r_j;
        self.vn[q] = g.vn;
        self.vt[0][q] = g.vt.x;
        self.vt[1][q] = g.vt.y;
        self.vt[2][q] = g.vt.z;
        for (slot, &c) in self.coef.iter_mut().zip(k) {
            slot[q] = c;
        }
        for (slot, &h) in self.hist.iter_mut().zip(history).take(self.stride) {
            slot[q] = h;
        }
        self.len = q + 1;
    }

    /// Contact q's output.
    #[inline(always)]
    pub fn output(&self, q: usize) -> Output {
        let v = |a: &[[f64; BLOCK]; 3]| Vec3::new(a[0][q], a[1][q], a[2][q]);
        Output {
            force: v(&self.force),
            torque_i: v(&self.torque_i),
            torque_j: v(&self.torque_j),
            spin_i: self.spin_i[q],
            spin_j: self.spin_j[q],
        }
    }

    /// Writes contact q's history into `h` (the slots the model uses).
    #[inline(always)]
    pub fn history_into(&self, q: usize, h: &mut History) {
        for (h, slot) in h.iter_mut().zip(&self.hist).take(self.stride) {
            *h = slot[q];
        }
    }

    /// Contact q as the parts see it, outputs zeroed.
    pub fn contact(&self, q: usize) -> Contact {
        let mut history = [0.0; MAX_HISTORY];
        self.history_into(q, &mut history);
        let v = |a: &[[f64; BLOCK]; 3]| Vec3::new(a[0][q], a[1][q], a[2][q]);
        let g = Geometry {
            i: self.i[q],
            j: self.j[q],
            is_wall: self.is_wall[q],
            pair: self.pair[q],
            n: v(&self.n),
            overlap: self.overlap[q],
            r_eff: self.r_eff[q],
            m_eff: self.m_eff[q],
            r_i: self.r_i[q],
            r_j: self.r_j[q],
            vn: self.vn[q],
            vt: v(&self.vt),
        };
        Contact::new(g, &self.coef.map(|c| c[q]), &history)
    }

    /// Stores a contact's results (as the parts left them) at q.
    pub fn set_result(&mut self, q: usize, c: &Contact) {
        let f = c.force();
        for (a, x) in [
            (&mut self.force, f),
            (&mut self.torque_i, c.torque_i),
            (&mut self.torque_j, c.torque_j),
        ] {
            a[0][q] = x.x;
            a[1][q] = x.y;
            a[2][q] = x.z;
        }
        self.spin_i[q] = c.spin_resist_i;
        self.spin_j[q] = c.spin_resist_j;
        for (slot, &h) in self.hist.iter_mut().zip(&c.history).take(self.stride) {
            slot[q] = h;
        }
    }
}

/// Contact physics over a block; updates the history slots in place.
pub trait Kernel: Sync {
    fn run(&self, ctx: &PartContext, b: &mut Block);
}

/// Any composition of parts, run part by part over the block as the parts define it.
#[derive(Debug, Clone, Copy)]
pub struct Generic<'a>(pub &'a ContactModel);

impl Kernel for Generic<'_> {
    fn run(&self, ctx: &PartContext, b: &mut Block) {
        let mut cs = [Contact::default(); BLOCK];
        for (q, c) in cs.iter_mut().enumerate().take(b.len) {
            *c = b.contact(q);
        }
        self.0.apply(ctx, &mut cs[..b.len]);
        for (q, c) in cs.iter().enumerate().take(b.len) {
            b.set_result(q, c);
        }
    }
}
