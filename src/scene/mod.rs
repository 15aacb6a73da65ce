//! The Rapier world of one trial: table, robot bodies, objects dropped and settled.
