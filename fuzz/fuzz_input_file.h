// The fuzz targets' one helper: the parsers under test read files, so each input is written to a file of its own
// (one per process, on /dev/shm when it exists) and the parser reads it back.
#pragma once

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

namespace superncn::fuzz {

// Writes data[0, size) to this process's input file `name` and returns its path.
inline std::string WriteInputFile(const std::string& name, const uint8_t* data, size_t size) {
  const std::string dir = std::filesystem::is_directory("/dev/shm") ? "/dev/shm" : "/tmp";
  const std::string path = dir + "/superncn_fuzz_" + std::to_string(getpid()) + "_" + name;
  std::ofstream(path, std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return path;
}

}  // namespace superncn::fuzz
