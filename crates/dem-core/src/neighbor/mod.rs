//! Broad phase: which pairs may touch. A cell list bins particles on a regular grid
//! ([`CellGrid`]); a Verlet list ([`NeighborList`]) keeps, for each particle, the others
//! within contact distance plus a skin, so it can be reused for many steps. The brute-force
//! search stays as the test oracle.
//!
//! Guarantee: between rebuilds, every pair that can be in contact (or within the adhesive
//! reach of a formed contact) is in the list. The list is rebuilt when
//! max_k (displacement_k + radius growth_k) > skin / 2, which bounds the approach of any
//! pair not listed at build time by the skin.

mod brute_force;
mod cell_list;
mod spatial_order;
mod verlet;

pub use brute_force::brute_force_pairs;
pub use cell_list::CellGrid;
pub use spatial_order::spatial_order;
pub use verlet::NeighborList;
pub(crate) use verlet::{Moved, displacement};
