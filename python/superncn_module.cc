// The Python module `superncn` (pybind11) over the C++ library, no reimplementation: the matcher facade (extract per
// image, match per pair) and the staged pipeline of superncn_colmap_match. Options are the commands' flags by name
// (max_image_size=1024 is --max_image_size 1024), parsed by the commands' own registration
// (colmap_plugin/matcher_flags.h, colmap_plugin/match_pipeline_flags.h), so names, defaults and errors are the
// commands'.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <mutex>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "colmap_db/database.h"
#include "colmap_db/image_integrity.h"
#include "colmap_db/image_reader.h"
#include "colmap_plugin/match_pipeline_flags.h"
#include "colmap_plugin/matcher_flags.h"
#include "formats/import_data.h"
#include "matcher/superncn_matcher.h"
#include "matcher/superncn_model.h"
#include "util/parse_arguments.h"

namespace py = pybind11;

namespace superncn {
namespace {

// A Python keyword value as the text of a flag: bools as true/false, lists and tuples joined by commas.
std::string FlagValue(const py::handle& value) {
  if (py::isinstance<py::bool_>(value)) return value.cast<bool>() ? "true" : "false";
  if (py::isinstance<py::list>(value) || py::isinstance<py::tuple>(value)) {
    std::string joined;
    for (const py::handle& item : value) joined += (joined.empty() ? "" : ",") + FlagValue(item);
    return joined;
  }
  return py::str(value).cast<std::string>();
}

std::string PathText(const py::handle& path) {
  return py::module_::import("os").attr("fspath")(path).cast<std::string>();
}

bool IsPath(const py::handle& value) { return py::isinstance<py::str>(value) || py::hasattr(value, "__fspath__"); }

// Parses "--name=value" arguments with the flags registered on `app`, by `parse` (the match command's
// ParseMatchPipelineArguments applies --preset). A CLI11 error (unknown name, bad value) becomes
// std::invalid_argument, which pybind11 raises as ValueError.
void ParseFlags(CLI::App* app, const std::vector<std::string>& arguments, const std::string& where,
                void (*parse)(CLI::App*, const std::vector<std::string>&) = ParseArgumentsInOrder) {
  try {
    parse(app, arguments);
  } catch (const CLI::ParseError& e) {
    throw std::invalid_argument(where + ": " + e.what());
  }
}

std::vector<std::string> KeywordFlags(const py::kwargs& kwargs) {
  std::vector<std::string> arguments;
  for (const auto& [key, value] : kwargs) {
    if (value.is_none()) continue;  // None: the flag's default
    arguments.push_back("--" + key.cast<std::string>() + "=" + FlagValue(value));
  }
  return arguments;
}

// The image as the network's input: 8-bit gray, from a path (decoded as the command decodes it) or a numpy array
// (HxW gray, HxWx1, or HxWx3 RGB).
cv::Mat GrayImage(const py::handle& image) {
  if (IsPath(image)) return DecodeCheckedImage(PathText(image), ImageColour::kGray);
  if (!py::isinstance<py::array>(image)) {
    throw py::type_error("image: expected a numpy array (HxW or HxWx3, uint8) or a path, got " +
                         py::str(py::type::of(image)).cast<std::string>());
  }
  const auto array = py::reinterpret_borrow<py::array>(image);
  if (!array.dtype().is(py::dtype::of<uint8_t>())) {
    throw py::type_error("image: dtype " + py::str(array.dtype()).cast<std::string>() +
                         ", expected uint8 (convert with array.astype(numpy.uint8))");
  }
  const auto shape_text =
      py::str(py::tuple(py::cast(std::vector<py::ssize_t>(array.shape(), array.shape() + array.ndim()))))
          .cast<std::string>();
  const bool gray = array.ndim() == 2 || (array.ndim() == 3 && array.shape(2) == 1);
  const bool rgb = array.ndim() == 3 && array.shape(2) == 3;
  if (!gray && !rgb) throw std::invalid_argument("image: shape " + shape_text + ", expected (H, W) or (H, W, 3)");
  if (array.shape(0) == 0 || array.shape(1) == 0) throw std::invalid_argument("image: empty, shape " + shape_text);
  if (array.shape(0) > 1 << 16 || array.shape(1) > 1 << 16) {
    throw std::invalid_argument("image: shape " + shape_text + ", larger than 65536 pixels on a side");
  }
  const auto contiguous = py::array_t<uint8_t, py::array::c_style>::ensure(array);
  const cv::Mat view(static_cast<int>(array.shape(0)), static_cast<int>(array.shape(1)), rgb ? CV_8UC3 : CV_8UC1,
                     const_cast<uint8_t*>(contiguous.data()));
  cv::Mat out;
  if (rgb) {
    cv::cvtColor(view, out, cv::COLOR_RGB2GRAY);
  } else {
    out = view.clone();
  }
  return out;
}

// The features of one image: numpy views for Python, the matcher's own object for match().
struct PyFeatures {
  ExtractedFeatures features;
  py::array_t<float> keypoints, scores;
  int width = 0, height = 0;
};

PyFeatures WrapFeatures(ExtractedFeatures features, int width, int height) {
  PyFeatures f;
  const py::ssize_t n = features.num_keypoints();
  f.keypoints = py::array_t<float>({n, py::ssize_t{2}});
  f.scores = py::array_t<float>({n});
  std::copy(features.keypoints.begin(), features.keypoints.end(), f.keypoints.mutable_data());
  std::copy(features.scores.begin(), features.scores.end(), f.scores.mutable_data());
  f.features = std::move(features);
  f.width = width;
  f.height = height;
  return f;
}

class PyMatcher {
 public:
  PyMatcher(const std::optional<std::string>& weights, bool allow_untrained, const py::kwargs& options) {
    CLI::App app;
    AddMatcherFlags(&app, &options_);
    ParseFlags(&app, KeywordFlags(options), "superncn.Matcher");
    const std::string path = weights ? *weights : DefaultWeightsPath();
    py::gil_scoped_release release;
    matcher_ = std::make_unique<SuperNCNMatcher>(options_, path, allow_untrained);
  }

  PyFeatures Extract(const py::handle& image, const py::handle& mask, bool apply_exif_orientation) {
    const cv::Mat gray = GrayImage(image);
    const int orientation = IsPath(image) && apply_exif_orientation ? ReadExifOrientation(PathText(image)) : 1;
    const cv::Mat mask_image = mask.is_none() ? cv::Mat() : GrayImage(mask);
    ExtractedFeatures features;
    {
      py::gil_scoped_release release;
      std::lock_guard<std::mutex> lock(mutex_);
      features = matcher_->Extract(gray, orientation);
      if (!mask_image.empty()) {
        features = matcher_->FromArrays(KeepKeypointsInMask(SuperNCNMatcher::ToArrays(features), mask_image, "mask"));
      }
    }
    return WrapFeatures(std::move(features), gray.cols, gray.rows);
  }

  py::tuple Match(const PyFeatures& a, const PyFeatures& b) {
    MatchedKeypoints matched;
    {
      py::gil_scoped_release release;
      std::lock_guard<std::mutex> lock(mutex_);
      matched = matcher_->Match(a.features, b.features);
    }
    const py::ssize_t m = static_cast<py::ssize_t>(matched.matches.size());
    py::array_t<int32_t> matches({m, py::ssize_t{2}});
    py::array_t<float> scores({m});
    auto idx = matches.mutable_unchecked<2>();
    for (py::ssize_t i = 0; i < m; ++i) {
      idx(i, 0) = static_cast<int32_t>(matched.matches[i].first);
      idx(i, 1) = static_cast<int32_t>(matched.matches[i].second);
    }
    std::copy(matched.scores.begin(), matched.scores.end(), scores.mutable_data());
    return py::make_tuple(matches, scores);
  }

  const SuperNCNMatcherOptions& options() const { return options_; }
  std::string model() const { return matcher_->ModelFingerprint(); }

 private:
  SuperNCNMatcherOptions options_;
  std::unique_ptr<SuperNCNMatcher> matcher_;
  std::mutex mutex_;  // SuperNCNMatcher is not thread-safe, and the GIL is released while it runs
};

py::dict SummaryDict(const MatchPipelineSummary& s) {
  py::dict d;
  d["num_images"] = s.num_images;
  d["images_extracted"] = s.images_extracted;
  d["num_pairs"] = s.num_pairs;
  d["pairs_matched"] = s.pairs_matched;
  d["num_matches"] = s.num_matches;
  // The features whose keypoints the database holds: the refined file when refinement ran.
  d["features_path"] = s.refined_features_path.empty() ? s.features_path : s.refined_features_path;
  d["extracted_features_path"] = s.features_path;
  d["matches_path"] = s.matches_path;
  d["model"] = s.model;
  d["workers"] = s.workers;  // the seconds below are summed over the extract and match stages' workers
  d["seconds_encoder"] = s.seconds_encoder;
  d["seconds_nc"] = s.seconds_nc;
  d["seconds_merge"] = s.seconds_merge;
  if (s.import) {
    d["pairs_verified"] = s.import->pairs_verified;
    if (const auto& r = s.import->reconstruction) {
      d["model_path"] = r->model_path;
      d["num_registered_images"] = r->num_registered_images;
      d["num_points"] = r->num_points;
      d["mean_reprojection_error"] = r->mean_reprojection_error;
    }
  }
  d["text"] = s.ToString();
  return d;
}

py::dict MatchCollection(const py::object& database_path, const py::object& image_path, const py::object& pairs,
                         const py::kwargs& flags) {
  std::vector<std::string> arguments = {"--database_path=" + PathText(database_path),
                                        "--image_path=" + PathText(image_path)};
  std::optional<ImagePairNames> pair_list;
  if (!pairs.is_none()) {
    if (IsPath(pairs)) {
      arguments.push_back("--pairs_path=" + PathText(pairs));
    } else {
      std::vector<std::pair<std::string, std::string>> list;
      try {
        list = pairs.cast<std::vector<std::pair<std::string, std::string>>>();
      } catch (const py::cast_error&) {
        throw py::type_error("pairs: expected None, a path or a list of (name, name), got " +
                             py::str(py::type::of(pairs)).cast<std::string>());
      }
      pair_list = std::move(list);
    }
  }
  const std::vector<std::string> keyword = KeywordFlags(flags);
  arguments.insert(arguments.end(), keyword.begin(), keyword.end());
  MatchPipelineOptions options;
  CLI::App app;
  AddMatchPipelineFlags(&app, &options);
  ParseFlags(&app, arguments, "superncn.match_collection", ParseMatchPipelineArguments);
  options.pairs = std::move(pair_list);  // checked by RunMatchPipeline with the rest
  MatchPipelineSummary summary;
  {
    py::gil_scoped_release release;
    summary = RunMatchPipeline(options);
  }
  return SummaryDict(summary);
}

// The flags of the matcher and their defaults, as the command's --help lists them.
py::dict MatcherDefaults() {
  SuperNCNMatcherOptions options;
  CLI::App app;
  AddMatcherFlags(&app, &options);
  py::dict defaults;
  for (const CLI::Option* option : app.get_options()) {
    if (option == app.get_help_ptr() || option->get_lnames().empty()) continue;
    defaults[py::str(option->get_lnames().front())] = option->get_default_str();
  }
  return defaults;
}

}  // namespace
}  // namespace superncn

PYBIND11_MODULE(superncn, m) {
  using namespace superncn;
  m.doc() =
      "SuperNCN keypoints and matches (C++ / libtorch) for COLMAP.\n\n"
      "Pixel convention: COLMAP's, (0, 0) is the top-left corner of the image (pixel centres at +0.5), as in the\n"
      "database; hloc's h5 files (the pipeline's features / matches files) put pixel centres at integers.\n"
      "Options are the commands' flags by name: Matcher(max_image_size=1024) is --max_image_size 1024.";
  m.attr("__version__") = SUPERNCN_VERSION;
  // Bad input is a ValueError, whichever file it is in (README, "Python"): superncn.InputError, or one of its named
  // subclasses (pybind11 tries the last registered translator first, so the base is registered first).
  const auto& input_error = py::register_exception<InputError>(m, "InputError", PyExc_ValueError);
  py::register_exception<CheckpointError>(m, "CheckpointError", input_error.ptr());
  py::register_exception<ImageDataError>(m, "ImageDataError", input_error.ptr());
  py::register_exception<DatabaseError>(m, "DatabaseError", input_error.ptr());
  py::register_exception<InputFileError>(m, "InputFileError", input_error.ptr());

  py::class_<PyFeatures>(m, "Features", "Keypoints of one image (and what match() needs of it).")
      .def_readonly("keypoints", &PyFeatures::keypoints, "[N, 2] float32, COLMAP's pixel convention")
      .def_readonly("scores", &PyFeatures::scores, "[N] float32, keypoint probability")
      .def_property_readonly(
          "image_size", [](const PyFeatures& f) { return py::make_tuple(f.width, f.height); },
          "(width, height) of the image")
      .def("__len__", [](const PyFeatures& f) { return f.features.num_keypoints(); })
      .def("__repr__", [](const PyFeatures& f) {
        return "<superncn.Features " + std::to_string(f.features.num_keypoints()) + " keypoints of a " +
               std::to_string(f.width) + "x" + std::to_string(f.height) + " image>";
      });

  py::class_<PyMatcher>(
      m, "Matcher",
      "SuperNCN matcher. weights: a checkpoint file or a shipped model's name such as superncn_v9.pt\n"
      "(None: the installed model or $SUPERNCN_WEIGHTS);\n"
      "allow_untrained: random weights when none are found (tests only); other keywords: the\n"
      "matcher's flags of superncn_colmap_match (see matcher_defaults()).")
      .def(py::init<const std::optional<std::string>&, bool, const py::kwargs&>(), py::arg("weights") = py::none(),
           py::arg("allow_untrained") = false)
      .def("extract", &PyMatcher::Extract, py::arg("image"), py::arg("mask") = py::none(),
           py::arg("apply_exif_orientation") = true,
           "Features of an image: a numpy array (HxW gray or HxWx3 RGB, uint8) or a path (decoded as the command\n"
           "decodes it; the network sees it upright by its EXIF tag, keypoints in the stored grid, as COLMAP reads\n"
           "it). mask: an image of the stored size (array or path); no keypoints where it is 0 (--mask_path).")
      .def("match", &PyMatcher::Match, py::arg("features0"), py::arg("features1"),
           "Matches of two images' features: (matches [M, 2] int32 keypoint indices, scores [M] float32).")
      .def_property_readonly("model", &PyMatcher::model, "the weights' file name and hash")
      .def_property_readonly("extraction_stamp", [](const PyMatcher& p) { return p.options().ExtractionStamp(); })
      .def_property_readonly("matching_stamp", [](const PyMatcher& p) { return p.options().MatchingStamp(); });

  m.def("match_collection", &MatchCollection, py::arg("database_path"), py::arg("image_path"),
        py::arg("pairs") = py::none(),
        "Runs superncn_colmap_match: keypoints and matches of the images into the COLMAP database, COLMAP's\n"
        "verification, optionally mapping (reconstruct=True, output_path=...). pairs: None (pairing=...), a pairs\n"
        "file, or a list of (name, name). Other keywords: the command's flags. Returns the summary as a dict.");
  m.def(
      "read_image",
      [](const py::object& path) {
        const cv::Mat gray = DecodeCheckedImage(PathText(path), ImageColour::kGray);
        py::array_t<uint8_t> out({static_cast<py::ssize_t>(gray.rows), static_cast<py::ssize_t>(gray.cols)});
        for (int y = 0; y < gray.rows; ++y)
          std::copy(gray.ptr<uint8_t>(y), gray.ptr<uint8_t>(y) + gray.cols, out.mutable_data(y, 0));
        return out;
      },
      py::arg("path"), "The image as the command decodes it: HxW uint8 gray, EXIF orientation not applied.");
  m.def("matcher_defaults", &MatcherDefaults, "The matcher's flags and their defaults (the command's).");
  m.def(
      "default_weights",
      []() -> py::object {
        const std::string path = DefaultWeightsPath();
        if (path.empty()) return py::none();
        return py::str(path);
      },
      "The checkpoint used when weights=None ($SUPERNCN_WEIGHTS or the installed model), or None.");
}
