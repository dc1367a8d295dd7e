//! Test nodes on private iceoryx2 prefixes that clean up after themselves.

use std::ops::Deref;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

use iceoryx2::prelude::*;
use ipc_types::node_with_prefix;

/// A node on a prefix no other test (or test run) uses. Dropping it removes
/// everything iceoryx2 created under that prefix and checks nothing is left.
pub struct IsolatedNode {
    node: Option<Node<ipc::Service>>,
    prefix: String,
}

/// A prefix unique to this process, call and test: `fstest_<pid>_<n>_<test>_`.
pub fn unique_prefix(test: &str) -> String {
    static COUNTER: AtomicUsize = AtomicUsize::new(0);
    format!("fstest_{}_{}_{test}_", std::process::id(), COUNTER.fetch_add(1, Ordering::Relaxed))
}

/// A node named `test` on a fresh [`unique_prefix`].
#[allow(dead_code)] // not every test binary uses every helper
pub fn isolated_node(test: &str) -> IsolatedNode {
    let prefix = unique_prefix(test);
    let node = node_with_prefix(test, Some(&prefix)).expect("create isolated node");
    IsolatedNode::new(node, prefix)
}

impl IsolatedNode {
    /// Takes ownership of `node`, created on the unique `prefix`.
    pub fn new(node: Node<ipc::Service>, prefix: String) -> Self {
        Self { node: Some(node), prefix }
    }
}

impl Deref for IsolatedNode {
    type Target = Node<ipc::Service>;

    fn deref(&self) -> &Self::Target {
        self.node.as_ref().expect("node lives until drop")
    }
}

impl Drop for IsolatedNode {
    fn drop(&mut self) {
        let Some(node) = self.node.take() else {
            return;
        };
        let config = node.config().clone();
        drop(node);
        // Nodes and services vanish with their last owner; the per-prefix
        // global management segment (a node counter) outlives them by design.
        // SAFETY: the prefix is unique to this test, so no other node or
        // process uses this iceoryx2 domain.
        let removed = unsafe { iceoryx2::testing::remove_global_mgmt_segment::<ipc::Service>(&config) };
        if std::thread::panicking() {
            return;
        }
        assert_eq!(removed, Ok(true), "global management segment of {}", self.prefix);
        let root = String::from_utf8_lossy(config.global.root_path().as_bytes()).into_owned();
        let mut left = Vec::new();
        for dir in [Path::new("/dev/shm"), Path::new(&root)] {
            files_with_prefix(dir, &self.prefix, &mut left);
        }
        assert!(left.is_empty(), "left behind: {left:?}");
    }
}

/// Collects, recursively, the files under `dir` whose name starts with `prefix`.
fn files_with_prefix(dir: &Path, prefix: &str, found: &mut Vec<String>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if entry.file_name().to_string_lossy().starts_with(prefix) {
            found.push(path.display().to_string());
        }
        if path.is_dir() {
            files_with_prefix(&path, prefix, found);
        }
    }
}
