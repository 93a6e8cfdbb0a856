//! Validation of the device mechanics against theory (issue 3). One test binary; each
//! module compares the simulator with an analytic or independently computed answer.

mod common;

mod branch;
mod cantilever;
mod contact;
mod output;
mod shaped_tip;
