//! What holds with the library's default features alone: constructors that refuse bad values, the layers, the drop-in API.
//!
//! One test binary per area (each links the library and rapier once); one module per subject.

#[path = "../common/mod.rs"]
mod common;

mod constructors;
mod drop_in;
mod layers;
