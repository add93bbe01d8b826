//! Shared helpers of the scenario tests: where the test data lives.
