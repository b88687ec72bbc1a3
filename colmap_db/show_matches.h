// A picture of one image pair's matches in any COLMAP database (SuperNCN's or SIFT's): the two images side by side,
// the keypoints as dots, each raw match as a line, green when the pair's verified two-view geometry keeps it and red
// when it does not, and a title with the counts. For comparing matchers on one's own pairs.
#pragma once

#include <string>

namespace superncn {

struct ShowMatchesOptions {
  // The COLMAP database to read (opened read-only, never changed).
  std::string database_path;
  // The folder the database's image names are relative to.
  std::string image_path;
  // The pair, by image name as stored in the database.
  std::string image_name1, image_name2;
  // Draw only the verified inlier matches (the two_view_geometries row).
  bool verified_only = false;
  // Each image is scaled so that its long side is at most this many pixels in the picture.
  int max_side = 1200;
  // At most this many match lines, an evenly spaced subset of the matches (0: all); the title counts all.
  int max_lines = 300;
  // The PNG to write.
  std::string output_path;

  // Throws std::invalid_argument naming the field.
  void Check() const;
};

struct ShowMatchesSummary {
  int num_keypoints1 = 0, num_keypoints2 = 0;
  int num_matches = 0;        // raw matches (the matches table)
  int num_inliers = -1;       // verified inliers; -1 when the pair has no two-view geometry
  int width = 0, height = 0;  // of the picture
};

// Reads the pair, draws it and writes output_path. Throws std::invalid_argument naming the file or image that is
// missing or unreadable, before anything is written.
ShowMatchesSummary ShowMatches(const ShowMatchesOptions& options);

}  // namespace superncn
