//! Validation of the device mechanics against theory (issues 3 and 12). One test binary; each
//! module compares the simulator with an analytic or independently computed answer.

mod common;

mod branch;
mod cantilever;
mod capstan;
mod contact;
mod output;
mod shaped_tip;
mod terminus;
mod tip_force;
