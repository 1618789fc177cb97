//! Where the ticks come from: the kinematic simulation of the core ([`sim`]), a recorded log
//! ([`replay`]), or a robot over the link ([`robot`], on [`link`]).

pub mod link;
pub mod replay;
pub mod robot;
pub mod sim;
