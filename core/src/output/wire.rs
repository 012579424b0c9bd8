//! The serial wire format (to be written: COBS-framed postcard [`super::Report`] with a CRC).
