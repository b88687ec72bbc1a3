// Image files of a folder or a list, named as COLMAP names them (relative, '/' separated); the trainer, the
// evaluation and the database layer all list images this way.
#pragma once

#include <string>
#include <vector>

namespace superncn {

// Lists image files (jpg, jpeg, png, bmp, tif, tiff, pgm, ppm; any case) under root, recursively, sorted by name.
// Throws std::invalid_argument naming the folder when it does not exist.
std::vector<std::string> ListImageNames(const std::string& image_root);
// Reads an image list file (one name per line, '#' comments); throws naming the file and line for a bad line.
std::vector<std::string> ReadImageList(const std::string& list_path);
// A 64-bit FNV-1a-style hash of a file's bytes (its offset basis is not FNV's: kept, because the stamps of existing
// files carry it), 16 hex digits: identifies a checkpoint or a mask in the stamps of the stage files, not a security
// hash. Throws std::invalid_argument naming the file when it cannot be read.
std::string FileFingerprint(const std::string& path);

}  // namespace superncn
