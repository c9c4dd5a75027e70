# Every dependency is a Debian package; scripts/setup.sh installs them.
find_package(Torch REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(spdlog REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(sndfile REQUIRED IMPORTED_TARGET sndfile)
pkg_check_modules(soxr REQUIRED IMPORTED_TARGET soxr)
pkg_check_modules(xxhash REQUIRED IMPORTED_TARGET libxxhash)
find_package(Threads REQUIRED)
# Boost (header-only: Beast, Asio, Math) for `motion serve` (libmotion/serve) and the study
# server and statistics (libmotion/study); SQLite for the studies' answers.
find_package(Boost 1.74 REQUIRED)
find_package(SQLite3 REQUIRED)
