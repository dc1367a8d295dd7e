//! The model lab: compare a vehicle model with measured flights, see where
//! it fails, learn which physical effect is missing, add it and watch the
//! error fall. Every force it evaluates comes from `sim_plant::forces` and,
//! for a neighbour's downwash in fleet logs, `sim_plant::effects`: the same
//! code the simulator integrates.

pub mod candidates;
pub mod column_map;
pub mod compare;
pub mod csv_log;
pub mod dataset;
pub mod derivatives;
pub mod diagnose;
pub mod edit;
pub mod equivalence;
pub mod evaluate;
pub mod features;
pub mod file_io;
pub mod fit;
pub mod folds;
pub mod ground_contact;
pub mod header_names;
pub mod history;
pub mod mcap_log;
pub mod model_file;
pub mod model_forces;
pub mod neighbours;
pub mod plots;
pub mod regions;
pub mod report;
pub mod residual;
pub mod ros2_messages;
pub mod stats;
#[cfg(test)]
mod test_files;
