// Files that appear whole: a writer builds a new file beside its final name and links it into place, so a run
// killed midway leaves either nothing or the whole file there, never a half-written one that a rerun must refuse.
#pragma once

#include <string>

namespace superncn {

// "<path>.creating": where a new file for `path` is built.
std::string CreatingPathOf(const std::string& path);
// Puts the whole file at `whole` at `path`, which must not exist, and removes `whole` in every case. link() never
// replaces a file that appeared meanwhile; rename() serves where the file system has no hard links. Returns 0, or
// the errno of the failure (EEXIST: `path` appeared).
int LinkWholeFileIntoPlace(const std::string& whole, const std::string& path);

}  // namespace superncn
