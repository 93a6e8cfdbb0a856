//! Contact kernels, one file per pair of bodies (parry's `contact_<a>_<b>` naming).
//!
//! Only rod–vessel contact exists: the wire inside the catheter shares the catheter's
//! nodes, so there is no rod–rod contact to resolve.

mod contact_rod_vessel;

pub(crate) use contact_rod_vessel::{assemble_rod_vessel, friction_potential, gap_mm, NodeContact};
