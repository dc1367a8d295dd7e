//! The [`Payload`] trait shared by every bus payload, and the two macros that
//! keep the payload modules free of repeated code.

use core::fmt::Debug;

use iceoryx2::prelude::ZeroCopySend;

use crate::{SampleHeader, Stream};

/// A sample that travels on one flightstack stream.
///
/// Sealed: every payload lives in this crate, and nowhere else.
pub trait Payload: sealed::Sealed + Debug + Copy + PartialEq + Default + ZeroCopySend + 'static {
    /// The stream this payload travels on.
    const STREAM: Stream;

    /// The sample's timestamp and sequence number.
    fn header(&self) -> &SampleHeader;

    /// True when no float field holds NaN or an infinity; only such samples may be published.
    fn is_finite(&self) -> bool;
}

pub(crate) mod sealed {
    /// Keeps [`super::Payload`] implementable only inside this crate.
    pub trait Sealed {}
}

/// Finiteness of a float or an array of floats; used by [`impl_payload!`].
pub(crate) trait Finite {
    /// True when every float in `self` is finite.
    fn all_finite(&self) -> bool;
}

impl Finite for f32 {
    fn all_finite(&self) -> bool {
        self.is_finite()
    }
}

impl Finite for f64 {
    fn all_finite(&self) -> bool {
        self.is_finite()
    }
}

impl<T: Finite, const N: usize> Finite for [T; N] {
    fn all_finite(&self) -> bool {
        self.iter().all(Finite::all_finite)
    }
}

/// Implements [`Payload`] for a struct with a `header: SampleHeader` field.
///
/// `impl_payload!(Type, Stream::Variant, [float_field, ...]);` lists every
/// float (or float array) field, so `is_finite` checks all of them.
macro_rules! impl_payload {
    ($ty:ty, $stream:expr, [$($float:ident),* $(,)?]) => {
        impl $crate::payload::sealed::Sealed for $ty {}

        impl $crate::Payload for $ty {
            const STREAM: $crate::Stream = $stream;

            fn header(&self) -> &$crate::SampleHeader {
                &self.header
            }

            fn is_finite(&self) -> bool {
                true $(&& $crate::payload::Finite::all_finite(&self.$float))*
            }
        }
    };
}

/// Declares a `#[repr(u8)]` enum carried on the bus as a plain `u8`, with a
/// checked `from_u8` (unknown values are a [`crate::PayloadError`]) and `as_u8`.
///
/// Payload structs store the `u8`, never the enum: a byte from shared memory
/// that is no variant must not become an invalid enum value.
macro_rules! u8_enum {
    (
        $(#[$meta:meta])*
        pub enum $name:ident {
            $($(#[$vmeta:meta])* $variant:ident = $value:literal,)+
        }
    ) => {
        $(#[$meta])*
        #[repr(u8)]
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum $name {
            $($(#[$vmeta])* $variant = $value,)+
        }

        impl $name {
            /// Decodes the bus value; a value that is no variant is an error.
            pub fn from_u8(value: u8) -> Result<Self, $crate::PayloadError> {
                match value {
                    $($value => Ok(Self::$variant),)+
                    _ => Err($crate::PayloadError::UnknownVariant {
                        kind: stringify!($name),
                        value,
                    }),
                }
            }

            /// The value carried on the bus.
            pub fn as_u8(self) -> u8 {
                self as u8
            }
        }
    };
}

pub(crate) use {impl_payload, u8_enum};
