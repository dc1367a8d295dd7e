//! For tests: scratch directories (one per test name and process, removed on
//! drop) and hand-made samples.

use std::path::PathBuf;

use nalgebra::{UnitQuaternion, Vector3};

use crate::derivatives::{KernelRef, KinematicSample};

/// A level, still sample of flight 0 at `t` s with its centre at height `z` m.
pub fn still_sample(t: f64, z: f64) -> KinematicSample {
    KinematicSample {
        flight: 0,
        segment: 0,
        t_s: t,
        time_in_flight_s: t,
        position: Vector3::new(0.0, 0.0, z),
        velocity: Vector3::zeros(),
        acceleration: Vector3::zeros(),
        attitude: UnitQuaternion::identity(),
        pwm: [0.0; 4],
        kernel: KernelRef::default(),
        vbat: None,
        neighbours: Default::default(),
    }
}

/// A fresh directory under the system temp dir.
pub struct TestDir {
    root: PathBuf,
}

impl TestDir {
    /// Creates (or empties) `<temp>/model-lab-<name>-<pid>-<n>`, unique per
    /// call, so tests sharing a name can run in parallel.
    pub fn new(name: &str) -> Self {
        static NEXT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let root = std::env::temp_dir().join(format!("model-lab-{name}-{}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        std::fs::create_dir_all(&root).expect("create a test directory");
        Self { root }
    }

    /// The path of `name` in the directory.
    pub fn path(&self, name: &str) -> PathBuf {
        self.root.join(name)
    }

    /// Writes `text` to `name` in the directory; returns its path.
    pub fn write(&self, name: &str, text: &str) -> PathBuf {
        let path = self.path(name);
        std::fs::write(&path, text).expect("write a test file");
        path
    }
}

impl Drop for TestDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.root);
    }
}
