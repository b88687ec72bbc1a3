// The shared body of the executables' main(): process-wide setup, then the command, with one error path.
#pragma once

#include <functional>

namespace superncn {

// Calls KeepFreedMemoryForReuse() (process_memory.h), then run(argc, argv), and returns its exit code. An exception
// that escapes run is printed to stderr as "error: <what>" and gives EXIT_FAILURE: libraries throw, never exit.
int RunCommandMain(int argc, char** argv, const std::function<int(int, char**)>& run);

}  // namespace superncn
