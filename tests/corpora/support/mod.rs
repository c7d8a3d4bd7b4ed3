//! Test support shared by the corpus tests and the reconcile benchmark: the development corpus generator
//! ([`truth`]) and the adapter from a hammer-test set's manifest to a `reconcile` job document ([`adapter`]).
#![allow(dead_code)]

pub mod adapter;
pub mod scoring;
pub mod truth;
