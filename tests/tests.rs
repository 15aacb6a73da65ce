//! Integration tests of graspbench, one binary with a module per topic.

mod robot;
