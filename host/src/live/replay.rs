//! Replay of a recorded capture as a live stream (to be written).
