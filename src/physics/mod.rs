//! The physics core (docs/model.md §2-§7): precision and dimension ([`math`]), particles
//! ([`particles`]), the contact and bond law ([`law`]), the bond list ([`bond`]), damping
//! ([`damping`]), the integrator ([`integrate`]) and its stability bound ([`timestep`]),
//! the neighbour search ([`neighbor`]), the system and its time step ([`system`]), the
//! walls' layout ([`boundary`]), the measures of a state and a curve ([`measure`]) and
//! the instability watchdog ([`watchdog`]). Nothing here knows a deck or a test.

pub mod bond;
pub mod boundary;
pub mod damping;
pub mod integrate;
pub mod law;
pub mod math;
pub mod measure;
pub mod neighbor;
pub mod particles;
pub mod system;
pub mod timestep;
pub mod watchdog;
