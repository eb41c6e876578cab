// Compiles the precompiled header every test target reuses (tests/pch/CMakeLists.txt); the
// translation unit itself is empty.
