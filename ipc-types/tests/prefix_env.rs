//! `FLIGHTSTACK_IOX_PREFIX` picks the prefix when none is passed. Its own test
//! binary (own process), since it sets an environment variable.

mod common;

use common::{unique_prefix, IsolatedNode};
use iceoryx2::prelude::SemanticString;
use ipc_types::{node_with_prefix, open_publisher, Pose, PREFIX_ENV};

#[test]
fn prefix_comes_from_the_environment_when_not_given() {
    let prefix = unique_prefix("env");
    std::env::set_var(PREFIX_ENV, &prefix);
    let node = IsolatedNode::new(node_with_prefix("env", None).unwrap(), prefix.clone());
    assert_eq!(node.config().global.prefix.as_bytes(), prefix.as_bytes());
    let publisher = open_publisher::<Pose>(&node, "cf1").unwrap();
    drop(publisher);

    // An explicit prefix wins over the environment.
    let explicit = unique_prefix("explicit");
    let other = IsolatedNode::new(node_with_prefix("explicit", Some(&explicit)).unwrap(), explicit.clone());
    assert_eq!(other.config().global.prefix.as_bytes(), explicit.as_bytes());
    std::env::remove_var(PREFIX_ENV);
}
