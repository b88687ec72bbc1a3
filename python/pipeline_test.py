# superncn.match_collection: the database superncn_colmap_match writes, its hloc h5 files imported by superncn_import,
# workers, pairs as a list, and bad input raised as ValueError with the database untouched.
import shutil
import sqlite3
import subprocess

import pytest

import superncn
from conftest import BINARY_DIR, COURBEVOIE, shared_data

IMAGES = ["20131007_155702.jpg", "20131016_075706.jpg", "20131021_082709.jpg"]
OPTIONS = {"max_image_size": 320, "colmap_threads": 1}


@pytest.fixture
def images(tmp_path):
    folder = tmp_path / "images"
    folder.mkdir()
    for name in IMAGES:
        shutil.copy(shared_data(COURBEVOIE) / name, folder / name)
    return folder


def database_rows(path):
    """What the pipeline writes, by image name, so two databases compare row by row."""
    with sqlite3.connect(path) as db:
        return {
            "cameras": db.execute("SELECT model, width, height, params FROM cameras ORDER BY camera_id").fetchall(),
            "images": db.execute("SELECT image_id, name, camera_id FROM images ORDER BY name").fetchall(),
            "keypoints": db.execute("SELECT i.name, k.rows, k.cols, k.data FROM keypoints k "
                                    "JOIN images i USING (image_id) ORDER BY i.name").fetchall(),
            "matches": db.execute("SELECT pair_id, rows, data FROM matches ORDER BY pair_id").fetchall(),
            "geometries": db.execute("SELECT pair_id, rows, config, data FROM two_view_geometries "
                                     "ORDER BY pair_id").fetchall(),
        }


def run(tool, *arguments):
    subprocess.run([str(BINARY_DIR / tool), *map(str, arguments)], check=True, capture_output=True)


def test_match_collection_writes_the_commands_database_and_hloc_files(images, tmp_path):
    run("colmap_plugin/superncn_colmap_match", "--database_path", tmp_path / "command.db", "--image_path", images,
        "--max_image_size", 320, "--colmap_threads", 1)
    summary = superncn.match_collection(tmp_path / "python.db", images, **OPTIONS)
    assert summary["num_images"] == 3 and summary["num_pairs"] == 3 and summary["num_matches"] > 100
    assert summary["pairs_verified"] == 3
    expected = database_rows(tmp_path / "command.db")
    assert len(expected["keypoints"]) == 3 and len(expected["matches"]) == 3
    assert database_rows(tmp_path / "python.db") == expected
    # Its features and matches files are hloc's layout: superncn_import reads them into the same database.
    run("importer/superncn_import", "--database_path", tmp_path / "hloc.db", "--image_path", images,
        "--format", "hloc_h5", "--features_path", summary["features_path"], "--matches_path", summary["matches_path"],
        "--colmap_threads", 1)
    assert database_rows(tmp_path / "hloc.db") == expected


def test_workers_write_what_one_worker_writes(images, tmp_path):
    # Two workers of one thread each against the command on one thread: the same kernels, the same database.
    run("colmap_plugin/superncn_colmap_match", "--database_path", tmp_path / "one.db", "--image_path", images,
        "--max_image_size", 320, "--colmap_threads", 1, "--num_threads", 1)
    summary = superncn.match_collection(tmp_path / "two.db", images, workers=2, num_threads=2, **OPTIONS)
    assert summary["workers"] == 2 and summary["pairs_matched"] == 3
    assert database_rows(tmp_path / "two.db") == database_rows(tmp_path / "one.db")


def test_pairs_as_a_list_and_bad_input(images, tmp_path):
    database = tmp_path / "pairs.db"
    summary = superncn.match_collection(database, images, pairs=[(IMAGES[0], IMAGES[2])], skip_verification=True,
                                        **OPTIONS)
    assert summary["num_pairs"] == 1 and summary["pairs_matched"] == 1
    before = database.read_bytes()
    # The list goes to the pipeline as it is (no pairs file): a name that is not an image of the folder is refused.
    with pytest.raises(ValueError, match=r"pairs\[0\]: unknown image 'a b.jpg'"):
        superncn.match_collection(database, images, pairs=[(IMAGES[0], "a b.jpg")], **OPTIONS)
    with pytest.raises(ValueError, match=r"pairs\[1\]: image '.*' is paired with itself"):
        superncn.match_collection(database, images, pairs=[(IMAGES[0], IMAGES[1]), (IMAGES[2], IMAGES[2])], **OPTIONS)
    with pytest.raises(ValueError, match="nope.jpg"):
        superncn.match_collection(database, images, pairs=[(IMAGES[0], "nope.jpg")], **OPTIONS)
    (images / "broken.jpg").write_bytes(b"truncated")
    with pytest.raises(ValueError, match="broken.jpg: cannot decode image"):
        superncn.match_collection(database, images, **OPTIONS)
    with pytest.raises(ValueError, match="pairing"):
        superncn.match_collection(database, images, pairing="vocab_tree", **OPTIONS)
    with pytest.raises(ValueError, match="expected one of default, network, no_lc"):
        superncn.match_collection(database, images, preset="fastest", **OPTIONS)
    assert database.read_bytes() == before


def test_every_bad_input_is_a_value_error_and_wrong_types_a_type_error(images, tmp_path):
    # The README's promise: bad input raises a ValueError subclass naming the file, a wrong type TypeError.
    junk = tmp_path / "junk.db"
    junk.write_bytes(b"junk\n")
    with pytest.raises(superncn.DatabaseError, match="junk.db") as raised:
        superncn.match_collection(junk, images, **OPTIONS)
    assert isinstance(raised.value, superncn.InputError) and junk.read_bytes() == b"junk\n"
    with pytest.raises(ValueError, match="no_such_folder"):
        superncn.match_collection(tmp_path / "a.db", tmp_path / "no_such_folder", **OPTIONS)
    database = tmp_path / "stages.db"
    with pytest.raises(superncn.InputFileError, match="run --stage extract first") as raised:
        superncn.match_collection(database, images, stage="match", **OPTIONS)
    assert isinstance(raised.value, superncn.InputError)
    # One family: every kind of bad input in a file is a superncn.InputError, which is a ValueError.
    assert issubclass(superncn.InputError, ValueError)
    for kind in (superncn.DatabaseError, superncn.InputFileError, superncn.ImageDataError, superncn.CheckpointError):
        assert issubclass(kind, superncn.InputError), kind
    with pytest.raises(TypeError, match="pairs: expected None, a path or a list"):
        superncn.match_collection(database, images, pairs=123, **OPTIONS)


def test_a_preset_is_the_command_flags_it_names(images, tmp_path):
    # no_ha: quadrant-argmax keypoints without adaptation; an explicit flag wins over the preset's.
    keypoints = {}
    for name, flags in [("default", {}), ("no_ha", {"preset": "no_ha"}),
                        ("no_ha_nms", {"preset": "no_ha", "keypoint_nms_radius": 3})]:
        database = tmp_path / (name + ".db")
        superncn.match_collection(database, images, pairs=[(IMAGES[0], IMAGES[2])], skip_verification=True,
                                  **OPTIONS, **flags)
        keypoints[name] = database_rows(database)["keypoints"]
    assert keypoints["no_ha"] != keypoints["default"]
    assert keypoints["no_ha_nms"] != keypoints["no_ha"]
