//! The launcher's robot configuration as a library: `ap-launch` reads it, and the fuzz targets
//! (`fuzz/`) feed it any bytes.

pub mod config;
pub mod resources;
