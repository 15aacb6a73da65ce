//! Integration tests in one binary, one module per topic.

mod assets;
