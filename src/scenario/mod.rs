//! Scenarios: the TOML schema of an experiment and its seeded trial plans.
