//! Where samples go: each pixel sample's random numbers (hashed, so any
//! sample can be drawn alone) and the filter that weighs it into pixels.
//! Below geometry in the pipeline: it knows only the settings.

pub mod filter;
pub mod multijitter;
pub mod sampler;
