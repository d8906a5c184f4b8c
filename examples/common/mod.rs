//! Shared by every example: the common flags (`flags`), the JSON report (`report`), building
//! and running a scene headless (`run`), and the window (`window`: the crate's render plugin,
//! an orbit camera, the HUD and screenshots).
#![allow(dead_code)]

use std::path::PathBuf;
use std::time::{Duration, Instant};

use bevy::prelude::*;
use bevy_rapier3d::prelude::{NoUserData, RapierPhysicsPlugin, TimestepMode, Velocity};
use bevy_viscous_sph::prelude::*;
use bevy_viscous_sph::probes::ProbeSeries;

pub mod dam_break;
mod flags;
mod report;
mod run;
pub mod window;

pub use flags::*;
pub use report::*;
pub use run::*;
