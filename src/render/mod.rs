//! Drawing figures: [`geometry`] turns poses into capsule meshes on the CPU (unit-tested),
//! [`gpu`] draws them with the toon pipelines of `shaders/toon.wgsl` into offscreen targets,
//! and [`sheet`] lays out the class strips and the whole class sheet.

pub mod geometry;
pub mod gpu;
pub mod sheet;
