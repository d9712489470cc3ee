//! The transport boundary: every event, ack and message crosses it as a serializable
//! [`Envelope`]. The default [`InProcess`] transport queues envelopes per node in memory; a
//! networked transport (zenoh, say) implements the same trait without any change to task code,
//! because tasks only ever produce effects and the runtime turns them into envelopes.

use std::collections::{BTreeMap, VecDeque};

use prodc_ir::{SignalId, SignalKind, TaskId, Value};
use serde::{Deserialize, Serialize};

/// Who sent or receives an envelope: a task, or the Supervisor itself (its API sends events
/// and receives their acks).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum Endpoint {
    Supervisor,
    Task(TaskId),
}

/// One signal in flight.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Envelope {
    /// Unique per run, increasing in send order. For an event it is the request id that the
    /// receiver's ack answers.
    pub id: u64,
    pub kind: SignalKind,
    pub signal: SignalId,
    pub from: Endpoint,
    pub to: Endpoint,
    /// Every field's value, in field order.
    pub args: Vec<Value>,
    /// For an ack: the id of the event it answers.
    pub reply_to: Option<u64>,
    /// Simulated time of sending, in microseconds.
    pub sent_at_us: u64,
}

#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum TransportError {
    #[error("unknown node `{0}`")]
    UnknownNode(String),
    #[error("transport failure: {0}")]
    Other(String),
}

/// Moves envelopes between nodes. The runtime calls [`Transport::send`] for every envelope and
/// [`Transport::receive`] for each node it hosts, then applies inbox bounds itself.
pub trait Transport {
    /// Declares a node at start-up (Sec. III: "starting each computer").
    fn add_node(&mut self, node: &str) -> Result<(), TransportError>;
    /// Hands an envelope to the node `node` (where its receiver runs).
    fn send(&mut self, node: &str, envelope: Envelope) -> Result<(), TransportError>;
    /// The envelopes that arrived for `node`, in arrival order.
    fn receive(&mut self, node: &str) -> Vec<Envelope>;
}

/// The in-process transport: one FIFO queue per node, no sockets.
#[derive(Debug, Default)]
pub struct InProcess {
    queues: BTreeMap<String, VecDeque<Envelope>>,
}

impl InProcess {
    pub fn new() -> InProcess {
        InProcess::default()
    }
}

impl Transport for InProcess {
    fn add_node(&mut self, node: &str) -> Result<(), TransportError> {
        self.queues.entry(node.to_string()).or_default();
        Ok(())
    }

    fn send(&mut self, node: &str, envelope: Envelope) -> Result<(), TransportError> {
        match self.queues.get_mut(node) {
            Some(q) => {
                q.push_back(envelope);
                Ok(())
            }
            None => Err(TransportError::UnknownNode(node.to_string())),
        }
    }

    fn receive(&mut self, node: &str) -> Vec<Envelope> {
        self.queues.get_mut(node).map(|q| q.drain(..).collect()).unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn envelopes_survive_serialization_and_queue_per_node() {
        let envelope = Envelope {
            id: 7,
            kind: SignalKind::Ack,
            signal: SignalId(3),
            from: Endpoint::Task(TaskId(2)),
            to: Endpoint::Supervisor,
            args: vec![Value::Vec3([0.5, -1.0, 2.0]), Value::Str("grip".into()), Value::Int(-4)],
            reply_to: Some(5),
            sent_at_us: 16_666,
        };
        let json = serde_json::to_string(&envelope).unwrap();
        assert_eq!(serde_json::from_str::<Envelope>(&json).unwrap(), envelope);

        let mut t = InProcess::new();
        t.add_node("a").unwrap();
        t.add_node("b").unwrap();
        assert_eq!(t.send("c", envelope.clone()), Err(TransportError::UnknownNode("c".into())));
        t.send("a", envelope.clone()).unwrap();
        t.send("a", Envelope { id: 8, ..envelope.clone() }).unwrap();
        assert!(t.receive("b").is_empty());
        assert_eq!(t.receive("a").iter().map(|e| e.id).collect::<Vec<_>>(), [7, 8]);
        assert!(t.receive("a").is_empty());
    }
}
