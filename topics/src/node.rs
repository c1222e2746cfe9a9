//! A run's iceoryx2 node: one per role (plant, master, slave, recorder),
//! under the run's namespace, cleaning up after dead processes first.

use core::fmt;

use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;

use crate::error::OpenError;
use crate::header::Stamped;
use crate::port::{Publisher, Subscriber};
use crate::topic::Topic;
use crate::wake::{Wake, WakeListener};

/// A node could not be created.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NodeError {
    /// The node name or namespace is not valid for iceoryx2.
    Name,
    /// iceoryx2 refused to create the node (shared memory, permissions).
    Create,
}

impl fmt::Display for NodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Name => f.write_str("invalid iceoryx2 node name or namespace"),
            Self::Create => f.write_str(
                "iceoryx2 refused to create the node (is /dev/shm writable by this user?)",
            ),
        }
    }
}

impl std::error::Error for NodeError {}

/// An iceoryx2 node of one role, with the namespace its streams live
/// under (`teleop` by default; tests use their own so that runs in
/// parallel never meet).
///
/// Signal handling is left to the caller (iceoryx2's own handler would
/// swallow SIGINT/SIGTERM until a wait returned).
pub struct Node {
    node: iceoryx2::node::Node<ipc::Service>,
    namespace: String,
    /// Dead nodes (killed processes) whose resources were removed when
    /// this node was created.
    pub cleaned_dead_nodes: u64,
}

impl fmt::Debug for Node {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Node")
            .field("namespace", &self.namespace)
            .field("cleaned_dead_nodes", &self.cleaned_dead_nodes)
            .finish_non_exhaustive()
    }
}

/// Create the node `name` of a run under `namespace`, after removing the
/// shared-memory resources of every dead node (a process killed with
/// SIGKILL leaves its ports registered; without this a restarted role
/// would find its single-publisher streams taken).
pub fn open_node(namespace: &str, name: &str) -> Result<Node, NodeError> {
    // iceoryx2 warns on stderr that it found no config file and uses its
    // defaults, which is what this project wants: keep only errors.
    static QUIET: std::sync::Once = std::sync::Once::new();
    QUIET.call_once(|| iceoryx2::prelude::set_log_level(iceoryx2::prelude::LogLevel::Error));
    let node_name = NodeName::new(&format!("{namespace}/{name}")).map_err(|_| NodeError::Name)?;
    // iceoryx2 removes dead nodes when a node is created; count them first
    // so the caller can report that a killed process was cleaned up after.
    let dead_before = dead_nodes();
    let node = NodeBuilder::new()
        .name(&node_name)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|_| NodeError::Create)?;
    let cleaned = node.try_cleanup_dead_nodes();
    let left = dead_nodes();
    Ok(Node {
        node,
        namespace: namespace.to_owned(),
        cleaned_dead_nodes: dead_before.saturating_sub(left).max(cleaned.cleanups),
    })
}

/// Nodes on this host whose process died without removing them.
pub fn dead_nodes() -> u64 {
    count_dead(|_| true)
}

/// Dead nodes of the run `namespace` (named `NAMESPACE/ROLE` by
/// [`open_node`]). iceoryx2's cleanup is host-wide: any process that
/// opens a node may remove another run's dead ones, so a test asks
/// whether its own run's are gone, not who removed them.
pub fn dead_nodes_of(namespace: &str) -> u64 {
    let prefix = format!("{namespace}/");
    count_dead(|name| name.starts_with(&prefix))
}

fn count_dead(counted: impl Fn(&str) -> bool) -> u64 {
    let mut dead = 0;
    let _ = iceoryx2::node::Node::<ipc::Service>::list(Config::global_config(), |state| {
        if let iceoryx2::node::NodeState::Dead(view) = state {
            // A node whose details cannot be read is counted as anyone's.
            let name = view
                .details()
                .as_ref()
                .map(|d| d.name().as_str().to_owned());
            if name.as_deref().is_none_or(&counted) {
                dead += 1;
            }
        }
        CallbackProgression::Continue
    });
    dead
}

impl Node {
    /// The namespace of the run.
    pub fn namespace(&self) -> &str {
        &self.namespace
    }

    /// The iceoryx2 node, for the rare caller that needs a raw service
    /// (the benchmarks' raw-iceoryx2 baseline).
    pub fn raw(&self) -> &iceoryx2::node::Node<ipc::Service> {
        &self.node
    }

    pub(crate) fn service_name(&self, topic: &'static str) -> Result<ServiceName, OpenError> {
        ServiceName::new(&format!("{}/{topic}", self.namespace)).map_err(|_| OpenError::Name(topic))
    }

    fn service<T: Stamped>(
        &self,
        topic: &Topic<T>,
    ) -> Result<
        iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T, ()>,
        OpenError,
    > {
        let s = topic.settings;
        self.node
            .service_builder(&self.service_name(topic.name)?)
            .publish_subscribe::<T>()
            .history_size(s.history)
            .subscriber_max_buffer_size(s.buffer)
            .enable_safe_overflow(s.safe_overflow)
            .max_publishers(s.max_publishers)
            .max_subscribers(s.max_subscribers)
            .open_or_create()
            .map_err(|_| OpenError::Service(topic.name))
    }

    /// A publisher on `topic`.
    pub fn publisher<T: Stamped>(&self, topic: &Topic<T>) -> Result<Publisher<T>, OpenError> {
        let port = self
            .service(topic)?
            .publisher_builder()
            .create()
            .map_err(|_| OpenError::Port(topic.name))?;
        Ok(Publisher::new(topic.name, port))
    }

    /// A subscriber on `topic`.
    pub fn subscriber<T: Stamped>(&self, topic: &Topic<T>) -> Result<Subscriber<T>, OpenError> {
        let port = self
            .service(topic)?
            .subscriber_builder()
            .create()
            .map_err(|_| OpenError::Port(topic.name))?;
        Ok(Subscriber::new(topic.name, port))
    }

    fn event(
        &self,
        name: &'static str,
    ) -> Result<iceoryx2::service::port_factory::event::PortFactory<ipc::Service>, OpenError> {
        self.node
            .service_builder(&self.service_name(name)?)
            .event()
            .open_or_create()
            .map_err(|_| OpenError::Service(name))
    }

    /// The notifying end of the wake-up event `name` (by convention the
    /// name of the stream whose samples it announces).
    pub fn wake(&self, name: &'static str) -> Result<Wake, OpenError> {
        let port = self
            .event(name)?
            .notifier_builder()
            .create()
            .map_err(|_| OpenError::Port(name))?;
        Ok(Wake::new(name, port))
    }

    /// The listening end of the wake-up event `name`.
    pub fn wake_listener(&self, name: &'static str) -> Result<WakeListener, OpenError> {
        let port = self
            .event(name)?
            .listener_builder()
            .create()
            .map_err(|_| OpenError::Port(name))?;
        Ok(WakeListener::new(name, port))
    }
}
