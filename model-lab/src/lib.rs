//! The model lab: compare a vehicle model with measured flights, see where
//! it fails, learn which physical effect is missing, add it and watch the
//! error fall. Every force it evaluates comes from `sim_plant::forces`, the
//! same code the simulator integrates.

pub mod dataset;
pub mod derivatives;
pub mod model_file;
pub mod residual;
pub mod candidates;
pub mod features;
pub mod fit;
pub mod regions;
pub mod stats;
pub mod column_map;
pub mod csv_log;
pub mod edit;
pub mod history;
#[cfg(test)]
mod test_files;
pub mod diagnose;
pub mod evaluate;
pub mod compare;
pub mod plots;
pub mod report;
pub mod ground_contact;
