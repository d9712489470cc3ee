//! The compiled-program container written by `prodc compile` and loaded by the runtime without
//! the source.
//!
//! Layout: the 8-byte magic `PRODC\0IR`, the format version (`u32`, little endian; equal to
//! [`IR_VERSION`](crate::IR_VERSION)), the CRC-32 of the payload (`u32`, little endian), then the
//! payload: a postcard encoding of [`Compiled`]. A file of another version, a truncated or
//! damaged file, or something else entirely is refused with a [`LoadError`] that says which.
//!
//! The Rete networks are carried as opaque bytes: their image type belongs to the engine (this
//! crate does not depend on it), which versions and checks them itself
//! (`prodc_engine::NetworkImage::from_bytes`, `Session::from_image`).

use serde::{Deserialize, Serialize};

use crate::{IR_VERSION, Program};

pub const MAGIC: [u8; 8] = *b"PRODC\0IR";
const HEADER: usize = 16;

/// What a compiled file holds: the checked program — templates, rules in the IR's normalized
/// form, signals, and the tasks' state-machine tables — and the Rete networks built from it, so
/// that loading compiles no rule.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Compiled {
    pub program: Program,
    /// The network of a session over all the program's rules (`Session::new`): an engine
    /// `NetworkImage` as its bytes (`NetworkImage::to_bytes`).
    pub network: Vec<u8>,
    /// By task: the network of the task's own session (`Session::for_task`) for a conscious
    /// task, empty for the others.
    pub task_networks: Vec<Vec<u8>>,
}

#[derive(Debug, PartialEq, Eq)]
pub enum LoadError {
    /// Not a compiled prodc program at all.
    NotCompiled,
    /// Compiled by a prodc with another format version.
    Version { found: u32, expected: u32 },
    /// Shorter than its header says, or its checksum does not match: the file is damaged.
    Damaged(&'static str),
    /// The checksum matches but the payload does not decode (a bug, or a forged file).
    Decode(String),
}

impl std::fmt::Display for LoadError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LoadError::NotCompiled => f.write_str("not a compiled prodc program (no PRODC header)"),
            LoadError::Version { found, expected } => write!(
                f,
                "compiled by a prodc with format version {found}; this one reads version {expected}: compile the source again"
            ),
            LoadError::Damaged(why) => write!(f, "the compiled file is damaged: {why}"),
            LoadError::Decode(why) => write!(f, "the compiled file does not decode: {why}"),
        }
    }
}

impl std::error::Error for LoadError {}

/// Encodes a compiled program into the container.
pub fn encode(compiled: &Compiled) -> Vec<u8> {
    let payload = postcard::to_stdvec(compiled).expect("programs serialize");
    let mut out = Vec::with_capacity(HEADER + payload.len());
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&IR_VERSION.to_le_bytes());
    out.extend_from_slice(&crc32fast::hash(&payload).to_le_bytes());
    out.extend_from_slice(&payload);
    out
}

/// Decodes a container, checking magic, version and checksum first.
pub fn decode(bytes: &[u8]) -> Result<Compiled, LoadError> {
    if bytes.len() < MAGIC.len() || bytes[..MAGIC.len()] != MAGIC {
        return Err(LoadError::NotCompiled);
    }
    if bytes.len() < HEADER {
        return Err(LoadError::Damaged("truncated header"));
    }
    let word = |i: usize| u32::from_le_bytes(bytes[i..i + 4].try_into().expect("4 bytes"));
    let version = word(8);
    if version != IR_VERSION {
        return Err(LoadError::Version { found: version, expected: IR_VERSION });
    }
    let payload = &bytes[HEADER..];
    if crc32fast::hash(payload) != word(12) {
        return Err(LoadError::Damaged("checksum mismatch"));
    }
    postcard::from_bytes(payload).map_err(|e| LoadError::Decode(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Compiled {
        let program = Program::default();
        program.symbols.intern("nil");
        Compiled { program, network: vec![1, 0, 0, 0, 7], task_networks: vec![Vec::new()] }
    }

    #[test]
    fn round_trips() {
        let c = sample();
        assert_eq!(decode(&encode(&c)), Ok(c));
    }

    #[test]
    fn refuses_other_versions_damage_and_strangers() {
        let bytes = encode(&sample());
        let mut other = bytes.clone();
        other[8..12].copy_from_slice(&(IR_VERSION + 1).to_le_bytes());
        assert_eq!(decode(&other), Err(LoadError::Version { found: IR_VERSION + 1, expected: IR_VERSION }));
        let mut flipped = bytes.clone();
        *flipped.last_mut().expect("payload") ^= 0x40;
        assert_eq!(decode(&flipped), Err(LoadError::Damaged("checksum mismatch")));
        assert_eq!(decode(&bytes[..10]), Err(LoadError::Damaged("truncated header")));
        assert_eq!(decode(b"template t {}"), Err(LoadError::NotCompiled));
    }
}
