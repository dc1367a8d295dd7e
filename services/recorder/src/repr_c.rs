//! A payload as its `#[repr(C)]` bytes, little-endian, padding zeroed: the
//! same fixed-size struct the bus carries, as the `bridge` sends it between
//! machines and as Python's `struct` reads it ([`struct_format`]).
//!
//! The bytes are written field by field through the payloads' serde
//! `Serialize`, by hand, because copying a payload's memory would read its
//! padding, which is uninitialized (undefined behaviour), and the layout
//! crates (bytemuck, zerocopy) refuse types with padding. Every payload field
//! is a number or an array of numbers and the one nested struct (the header)
//! starts with its most-aligned field, so placing each number at the next
//! multiple of its own size and padding the end to the struct's size is
//! repr(C); `tests::the_bytes_are_the_compilers_layout_for_every_stream`
//! checks that for every stream. Reading the bytes back is a plain copy:
//! every bit pattern is a valid payload (ipc-types stores enums as `u8`, never
//! as enums, for the same reason: bytes from shared memory).

use ipc_types::{Payload, Stream};
use serde::ser::{Impossible, Serialize, SerializeStruct, SerializeTuple, Serializer};

/// Why bytes are not a sample of their stream.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ReprCError {
    /// The bytes are not the payload's size.
    #[error("{stream}: {got} bytes, a {stream} payload is {expected} bytes", stream = .stream.suffix())]
    WrongSize {
        /// The stream the bytes were meant for.
        stream: Stream,
        /// The payload's size, bytes.
        expected: usize,
        /// The size received, bytes.
        got: usize,
    },
    /// A float field holds NaN or an infinity, which the bus refuses.
    #[error("{}: a float field is NaN or infinite", .0.suffix())]
    NonFinite(Stream),
}

/// `payload`'s repr(C) bytes, little-endian, with zeroed padding;
/// `size_of::<T>()` long.
pub(crate) fn to_bytes<T: Payload + Serialize>(payload: &T) -> Vec<u8> {
    let mut writer = Writer { bytes: Vec::with_capacity(size_of::<T>()), codes: None };
    payload.serialize(&mut writer).expect("payloads are numbers and arrays of numbers");
    writer.pad_to(size_of::<T>());
    writer.bytes
}

/// The payload whose repr(C) bytes (little-endian) are `bytes`; an error if
/// they are not `size_of::<T>()` long or hold a non-finite float.
pub(crate) fn from_bytes<T: Payload>(bytes: &[u8]) -> Result<T, ReprCError> {
    if bytes.len() != size_of::<T>() {
        return Err(ReprCError::WrongSize { stream: T::STREAM, expected: size_of::<T>(), got: bytes.len() });
    }
    // Little-endian only: the bus's own byte order is the host's.
    const _: () = assert!(cfg!(target_endian = "little"), "the repr(C) bytes are little-endian");
    // SAFETY: `bytes` holds exactly size_of::<T>() initialized bytes, read
    // unaligned; every payload field is an integer or a float (or an array
    // of them), for which every bit pattern is a valid value.
    let payload: T = unsafe { std::ptr::read_unaligned(bytes.as_ptr().cast()) };
    if payload.is_finite() {
        Ok(payload)
    } else {
        Err(ReprCError::NonFinite(T::STREAM))
    }
}

/// The Python `struct` format of `T`'s bytes, e.g. `<2Q7dfiB7x` for a
/// `Pose` (little-endian, then each field's code, `x` for a padding byte).
pub(crate) fn struct_format<T: Payload + Serialize>() -> String {
    let mut writer = Writer { bytes: Vec::new(), codes: Some(String::new()) };
    T::default().serialize(&mut writer).expect("payloads are numbers and arrays of numbers");
    writer.pad_to(size_of::<T>());
    let codes: Vec<char> = writer.codes.unwrap_or_default().chars().collect();
    let mut format = String::from("<");
    for run in codes.chunk_by(|a, b| a == b) {
        if run.len() > 1 {
            format.push_str(&run.len().to_string());
        }
        format.push(run[0]);
    }
    format
}

/// The bytes written so far and, when asked for, their `struct` codes (one
/// per number, `x` per padding byte).
struct Writer {
    bytes: Vec<u8>,
    codes: Option<String>,
}

impl Writer {
    /// Appends one number's little-endian bytes at the next multiple of its size.
    fn number(&mut self, le_bytes: &[u8], code: char) {
        self.pad_to(self.bytes.len().next_multiple_of(le_bytes.len()));
        self.bytes.extend_from_slice(le_bytes);
        if let Some(codes) = &mut self.codes {
            codes.push(code);
        }
    }

    /// Zero bytes up to `len`.
    fn pad_to(&mut self, len: usize) {
        if let Some(codes) = &mut self.codes {
            codes.extend(std::iter::repeat_n('x', len.saturating_sub(self.bytes.len())));
        }
        self.bytes.resize(len.max(self.bytes.len()), 0);
    }
}

/// A serde type that is no number, array or struct: no payload has one.
#[derive(Debug)]
struct NotAPayloadField(String);

impl std::fmt::Display for NotAPayloadField {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "not a payload field: {}", self.0)
    }
}

impl std::error::Error for NotAPayloadField {}

impl serde::ser::Error for NotAPayloadField {
    fn custom<T: std::fmt::Display>(msg: T) -> Self {
        Self(msg.to_string())
    }
}

/// `fn serialize_<type>(self, v: <type>)` for each number type, writing its
/// little-endian bytes with its `struct` code.
macro_rules! numbers {
    ($($method:ident: $ty:ty => $code:literal),+ $(,)?) => {
        $(fn $method(self, v: $ty) -> Result<(), NotAPayloadField> {
            self.number(&v.to_le_bytes(), $code);
            Ok(())
        })+
    };
}

/// `fn serialize_<kind>(self, ...)` for each serde kind no payload field
/// has, returning an error naming it.
macro_rules! refused {
    ($($method:ident($($arg:ty),*) -> $ok:ty),+ $(,)?) => {
        $(fn $method(self, $(_: $arg),*) -> Result<$ok, NotAPayloadField> {
            Err(NotAPayloadField(stringify!($method).to_owned()))
        })+
    };
}

impl Serializer for &mut Writer {
    type Ok = ();
    type Error = NotAPayloadField;
    type SerializeSeq = Impossible<(), NotAPayloadField>;
    type SerializeTuple = Self;
    type SerializeTupleStruct = Impossible<(), NotAPayloadField>;
    type SerializeTupleVariant = Impossible<(), NotAPayloadField>;
    type SerializeMap = Impossible<(), NotAPayloadField>;
    type SerializeStruct = Self;
    type SerializeStructVariant = Impossible<(), NotAPayloadField>;

    numbers! {
        serialize_i8: i8 => 'b', serialize_i16: i16 => 'h', serialize_i32: i32 => 'i', serialize_i64: i64 => 'q',
        serialize_u8: u8 => 'B', serialize_u16: u16 => 'H', serialize_u32: u32 => 'I', serialize_u64: u64 => 'Q',
        serialize_f32: f32 => 'f', serialize_f64: f64 => 'd',
    }

    refused! {
        serialize_bool(bool) -> (), serialize_char(char) -> (), serialize_str(&str) -> (),
        serialize_bytes(&[u8]) -> (), serialize_none() -> (), serialize_unit() -> (),
        serialize_unit_struct(&'static str) -> (),
        serialize_unit_variant(&'static str, u32, &'static str) -> (),
        serialize_seq(Option<usize>) -> Self::SerializeSeq,
        serialize_tuple_struct(&'static str, usize) -> Self::SerializeTupleStruct,
        serialize_tuple_variant(&'static str, u32, &'static str, usize) -> Self::SerializeTupleVariant,
        serialize_map(Option<usize>) -> Self::SerializeMap,
        serialize_struct_variant(&'static str, u32, &'static str, usize) -> Self::SerializeStructVariant,
    }

    fn serialize_some<T: ?Sized + Serialize>(self, _: &T) -> Result<(), NotAPayloadField> {
        Err(NotAPayloadField("an Option".to_owned()))
    }

    fn serialize_newtype_struct<T: ?Sized + Serialize>(self, _: &'static str, v: &T) -> Result<(), NotAPayloadField> {
        v.serialize(self)
    }

    fn serialize_newtype_variant<T: ?Sized + Serialize>(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
        _: &T,
    ) -> Result<(), NotAPayloadField> {
        Err(NotAPayloadField(format!("enum variant {variant}")))
    }

    /// An array: its elements one after the other.
    fn serialize_tuple(self, _: usize) -> Result<Self, NotAPayloadField> {
        Ok(self)
    }

    /// A struct: its fields in declaration order (repr(C) keeps it).
    fn serialize_struct(self, _: &'static str, _: usize) -> Result<Self, NotAPayloadField> {
        Ok(self)
    }
}

impl SerializeTuple for &mut Writer {
    type Ok = ();
    type Error = NotAPayloadField;

    fn serialize_element<T: ?Sized + Serialize>(&mut self, v: &T) -> Result<(), NotAPayloadField> {
        v.serialize(&mut **self)
    }

    fn end(self) -> Result<(), NotAPayloadField> {
        Ok(())
    }
}

impl SerializeStruct for &mut Writer {
    type Ok = ();
    type Error = NotAPayloadField;

    fn serialize_field<T: ?Sized + Serialize>(&mut self, _: &'static str, v: &T) -> Result<(), NotAPayloadField> {
        v.serialize(&mut **self)
    }

    fn end(self) -> Result<(), NotAPayloadField> {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::AnySample;
    use ipc_types::{Pose, SampleHeader};

    #[test]
    fn a_pose_is_its_fields_at_their_offsets() {
        let pose = Pose::new(SampleHeader::new(7, 9), [1.5, -2.0, 0.25], [1.0, 0.0, 0.0, 0.0], -3, true, 0.004);
        let bytes = to_bytes(&pose);
        assert_eq!(bytes.len(), size_of::<Pose>());
        let f64_at = |at: usize| f64::from_le_bytes(bytes[at..at + 8].try_into().unwrap());
        assert_eq!(u64::from_le_bytes(bytes[8..16].try_into().unwrap()), 9);
        assert_eq!(f64_at(std::mem::offset_of!(Pose, position_m) + 8), -2.0);
        assert_eq!(i32::from_le_bytes(bytes[76..80].try_into().unwrap()), -3);
        assert_eq!(bytes[80], 1);
        assert!(bytes[81..].iter().all(|&b| b == 0), "padding is zero");
        assert_eq!(from_bytes::<Pose>(&bytes), Ok(pose));
        assert_eq!(struct_format::<Pose>(), "<2Q7dfiB7x");
    }

    /// Bytes 1, 2, 3, ... up to 61 and again (every float they hold is
    /// finite) read as a payload (a copy: the compiler's layout) and written
    /// back field by field (this module's layout) come back unchanged but
    /// for the padding, which is zero: the two layouts agree.
    #[test]
    fn the_bytes_are_the_compilers_layout_for_every_stream() {
        for &stream in Stream::all() {
            let pattern: Vec<u8> = (0..AnySample::size_of(stream)).map(|i| (i % 61) as u8 + 1).collect();
            let written = AnySample::from_bytes(stream, &pattern).unwrap().to_bytes();
            assert_eq!(written.len(), pattern.len(), "{stream:?}");
            let format = AnySample::struct_format(stream);
            let mut zeroed = 0;
            for (at, (&w, &p)) in written.iter().zip(&pattern).enumerate() {
                assert!(w == p || w == 0, "{stream:?} byte {at}: {w} for {p} ({format})");
                zeroed += usize::from(w == 0);
            }
            assert_eq!(zeroed, padding_bytes(&format), "{stream:?}: {format}");
        }
    }

    /// The padding bytes a `struct` format names (`x`, `7x`).
    fn padding_bytes(format: &str) -> usize {
        let (mut count, mut run) = (0, String::new());
        for c in format.chars() {
            if c.is_ascii_digit() {
                run.push(c);
                continue;
            }
            if c == 'x' {
                count += run.parse().unwrap_or(1);
            }
            run.clear();
        }
        count
    }

    #[test]
    fn wrong_sizes_and_non_finite_floats_are_refused() {
        let bytes = to_bytes(&Pose::default());
        assert_eq!(
            from_bytes::<Pose>(&bytes[1..]),
            Err(ReprCError::WrongSize { stream: Stream::Pose, expected: 88, got: 87 })
        );
        let mut nan = bytes.clone();
        nan[16..24].copy_from_slice(&f64::NAN.to_le_bytes());
        assert_eq!(from_bytes::<Pose>(&nan), Err(ReprCError::NonFinite(Stream::Pose)));
        assert_eq!(ReprCError::NonFinite(Stream::Pose).to_string(), "pose: a float field is NaN or infinite");
    }
}
