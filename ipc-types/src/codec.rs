//! The one codec for messages whose structure varies (docs/rules.md, "IPC"): a pool's full listing,
//! the recorded run log. Serde types, encoded with bincode 2 into a `[u8]` sample or a file; kept
//! behind these two functions so the encoding can be swapped.

use serde::Serialize;
use serde::de::DeserializeOwned;

/// Largest message decoded, so a damaged length cannot make a reader allocate without bound.
pub const MAX_MESSAGE: usize = 64 * 1024 * 1024;

/// Why bytes could not be decoded.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CodecError(pub String);

impl std::fmt::Display for CodecError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "cannot decode message: {}", self.0)
    }
}

impl std::error::Error for CodecError {}

fn config() -> impl bincode::config::Config {
    bincode::config::standard().with_limit::<MAX_MESSAGE>()
}

pub fn encode<T: Serialize>(value: &T) -> Vec<u8> {
    // Encoding our own plain data types into a Vec cannot fail; an empty message is the fallback.
    bincode::serde::encode_to_vec(value, config()).unwrap_or_default()
}

pub fn decode<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, CodecError> {
    bincode::serde::decode_from_slice(bytes, config())
        .map(|(v, _)| v)
        .map_err(|e| CodecError(e.to_string()))
}
