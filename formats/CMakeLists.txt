# superncn_formats: the file formats that the importer and the staged pipeline both stand on: the HDF5 layer,
# hloc's features / matches layout, COLMAP's text files, the shard files' names, strecha's camera files, and the
# in-memory data they fill (import_data.h). Over the database layer's types only.
superncn_add_library(NAME superncn_formats
  SRCS import_data.cc h5_file.cc h5_journal.cc colmap_text_format.cc hloc_h5_format.cc shards.cc strecha_cameras.cc
  PUBLIC_LINK superncn_colmap_db ${HDF5_C_LIBRARIES})
target_include_directories(superncn_formats PUBLIC ${HDF5_C_INCLUDE_DIRS})

superncn_add_test(FOLDER formats NAME colmap_text_format_test SRCS colmap_text_format_test.cc LINK superncn_formats)
superncn_add_test(FOLDER formats NAME hloc_h5_format_test SRCS hloc_h5_format_test.cc
  LINK superncn_formats ${HDF5_C_LIBRARIES})
if(TARGET formats_hloc_h5_format_test)
  target_include_directories(formats_hloc_h5_format_test PRIVATE ${HDF5_C_INCLUDE_DIRS})
endif()
superncn_add_test(FOLDER formats NAME h5_file_test SRCS h5_file_test.cc LINK superncn_formats ${HDF5_C_LIBRARIES})
superncn_add_test(FOLDER formats NAME h5_journal_test SRCS h5_journal_test.cc LINK superncn_formats ${HDF5_C_LIBRARIES})
superncn_add_test(FOLDER formats NAME shards_test SRCS shards_test.cc LINK superncn_formats TIMEOUT 60)
