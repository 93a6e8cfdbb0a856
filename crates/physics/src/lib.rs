//! Device mechanics for endonav (to be written: see issue 3).
#![warn(missing_docs)]
