//! The one place that knows the payload codec (bincode 2.0.1 through serde).
//!
//! Fixed-width little-endian integers make files identical on every platform; the decode limit
//! bounds what a corrupt length prefix inside a payload can make the decoder allocate.

use crate::{Problem, MAX_PAYLOAD_LEN};

const LIMIT: usize = MAX_PAYLOAD_LEN as usize;

fn config() -> impl bincode::config::Config {
    bincode::config::standard()
        .with_little_endian()
        .with_fixed_int_encoding()
        .with_limit::<LIMIT>()
}

pub(crate) fn to_bytes<T: serde::Serialize>(value: &T) -> Result<Vec<u8>, Problem> {
    bincode::serde::encode_to_vec(value, config()).map_err(|e| Problem::Encode(e.to_string()))
}

/// What a decoding error means for a user. bincode's `Display` is its `Debug` (for example
/// `UnexpectedEnd { additional: 1 }`), which says nothing to someone holding a damaged file.
fn describe(e: &bincode::error::DecodeError) -> String {
    use bincode::error::DecodeError as E;
    match e {
        // `additional` is only what the last read missed, not what the file lacks.
        E::UnexpectedEnd { .. } => {
            "the data ends early (a length or count inside it is larger than what follows)".into()
        }
        E::LimitExceeded => {
            format!("a length or count inside it exceeds the limit of {MAX_PAYLOAD_LEN} bytes")
        }
        E::UnexpectedVariant {
            type_name, found, ..
        } => format!("variant {found} of {type_name} does not exist"),
        E::Utf8 { .. } => "a text field is not valid UTF-8".into(),
        E::InvalidBooleanValue(v) => format!("a boolean field holds {v}, not 0 or 1"),
        E::OutsideUsizeRange(v) => format!("the count {v} does not fit this machine"),
        E::OtherString(m) => m.clone(),
        other => other.to_string(),
    }
}

pub(crate) fn from_bytes<T: serde::de::DeserializeOwned>(bytes: &[u8]) -> Result<T, Problem> {
    let (value, used) = bincode::serde::decode_from_slice(bytes, config())
        .map_err(|e| Problem::Decode(describe(&e)))?;
    if used != bytes.len() {
        return Err(Problem::Decode(format!(
            "{} unused bytes after the value",
            bytes.len() - used
        )));
    }
    Ok(value)
}
