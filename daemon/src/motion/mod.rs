//! Jerk-limited motion: the official ruckig C++ library behind an allocation-free C ABI shim.
