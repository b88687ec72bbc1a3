// Runs a child process with its stdout and stderr captured together.
#pragma once

#include <string>
#include <vector>

namespace superncn {

struct ProcessResult {
  int exit_code = -1;  // exit status, or 128 + signal when killed
  std::string output;  // stdout and stderr, interleaved as written
  // The last `n` lines of output, for error messages.
  std::string Tail(int n) const;
};

// Runs argv[0] (searched in PATH) with the arguments; when `echo` is true, also copies the output to stderr as it
// comes. A program that cannot be executed gives exit code 127 and "cannot run <program>: <reason>" in the output;
// throws std::runtime_error when no child process can be made (pipe, fork). The child is killed when the calling
// process dies.
ProcessResult RunProcess(const std::vector<std::string>& argv, bool echo = false);

// The commit the current folder's git checkout is at (40 hex digits), or "unknown" outside one: what a trained
// model records of the trainer that made it.
std::string GitHeadCommit();

// Full path of `program` found in PATH, or "" when absent.
std::string FindInPath(const std::string& program);

}  // namespace superncn
