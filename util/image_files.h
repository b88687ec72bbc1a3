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

}  // namespace superncn
