//! 3-BUILD (thesis chapter IV, 3-SPACE FORM): from the steregions of EYES to a polygonal model
//! of the apparent scene in the robot's 3-space, and its outputs — mesh files, a disparity
//! map, and the thesis's views of the scene with the cameras drawn.
//!
//! The library is pure: it reads a `protocol::Fusion` and writes bytes or images; files and
//! IPC belong to the `build3d` binary.

pub mod disparity;
pub mod export;
pub mod model;
pub mod order;
pub mod outline;
pub mod polygons;
pub mod raster;
pub mod refine;
pub mod rig;
pub mod scope;
pub mod surfaces;
pub mod views;

pub use model::{build, BuildParams, BuildStats, Model};
pub use order::OrderRule;
pub use rig::{Camera, Rig, RigError};
pub use scope::ScopeParams;
