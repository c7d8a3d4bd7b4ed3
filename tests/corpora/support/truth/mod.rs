//! The development corpus's truth model: an independent model of bars with concealed effects and of the hammer test
//! that records them, sharing no code path with the fitting models (own finite elements instead of the exact
//! dynamic-stiffness solver; modal time responses, a sensor chain and noise instead of measured data).
//!
//! * [`fe`] — own Euler–Bernoulli/Timoshenko finite elements with a base DOF, masses, springs, bores.
//! * [`hammer`] — half-sine hits, modal responses with friction, chain, anti-alias filter, noise, mains, saturation.
//! * [`devset`] — sets of CSV recordings with a manifest, one concealed effect (or none), varied acquisition.
//!
//! Test support only: the exam does not ship with the product.

pub mod devset;
pub mod fe;
pub mod hammer;
