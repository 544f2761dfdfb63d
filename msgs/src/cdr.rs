//! CDR (little endian, XCDR1) payloads as ROS 2 puts them on the wire and
//! into MCAP `cdr` channels: a 4-byte encapsulation header `00 01 00 00`,
//! then the fields, aligned relative to the end of the header.

use byteorder::LittleEndian;
use serde::{Serialize, de::DeserializeOwned};

/// Encapsulation header of a little-endian plain CDR payload.
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

#[derive(Debug, thiserror::Error)]
pub enum CdrError {
    #[error("CDR payload too short for its encapsulation header ({0} bytes)")]
    TooShort(usize),
    #[error("unsupported CDR encapsulation {0:02x?} (only little-endian CDR, 00 01, is used)")]
    Encapsulation([u8; 2]),
    #[error("CDR decode: {0}")]
    Decode(#[from] cdr_encoding::Error),
    #[error("{0} trailing bytes after the message")]
    Trailing(usize),
    #[error("no message type {0} in toddler_msgs")]
    UnknownType(String),
}

/// Serialises `value` with the encapsulation header.
pub fn to_cdr<T: Serialize>(value: &T) -> Vec<u8> {
    let mut out = CDR_LE_HEADER.to_vec();
    cdr_encoding::to_writer::<T, LittleEndian, _>(&mut out, value)
        .expect("serialising into a Vec cannot fail for plain message structs");
    out
}

/// Length of the `T` message at the start of `payload`, header included.
pub fn message_len<T: DeserializeOwned>(payload: &[u8]) -> Result<usize, CdrError> {
    if payload.len() < 4 {
        return Err(CdrError::TooShort(payload.len()));
    }
    if payload[..2] != CDR_LE_HEADER[..2] {
        return Err(CdrError::Encapsulation([payload[0], payload[1]]));
    }
    let (_, used) = cdr_encoding::from_bytes::<T, LittleEndian>(&payload[4..])?;
    Ok(4 + used)
}

/// Parses a payload written by [`to_cdr`] (or any ROS 2 peer). Up to 3 bytes
/// of padding after the message are accepted, as some DDS vendors pad.
pub fn from_cdr<T: DeserializeOwned>(payload: &[u8]) -> Result<T, CdrError> {
    if payload.len() < 4 {
        return Err(CdrError::TooShort(payload.len()));
    }
    if payload[..2] != CDR_LE_HEADER[..2] {
        return Err(CdrError::Encapsulation([payload[0], payload[1]]));
    }
    let body = &payload[4..];
    let (value, used) = cdr_encoding::from_bytes::<T, LittleEndian>(body)?;
    match body.len() - used {
        0..=3 => Ok(value),
        n => Err(CdrError::Trailing(n)),
    }
}
