#include "util/command_main.h"

#include <cstdlib>
#include <exception>
#include <iostream>

#include "util/process_memory.h"

namespace superncn {

int RunCommandMain(int argc, char** argv, const std::function<int(int, char**)>& run) {
  KeepFreedMemoryForReuse();  // freed buffers reused, not faulted in again
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return EXIT_FAILURE;
  }
}

}  // namespace superncn
