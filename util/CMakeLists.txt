# superncn_util: the helpers every folder uses (the executables' main, whole-file writes, image lists, threads,
# memory, subprocesses, progress, timers, plots, the plain geometry of homographies and camera pairs, the capture
# conditions); depends on nothing of the project, so every build (torch-only, torch-free, full) has it.
superncn_add_library(NAME superncn_util
  SRCS command_main.cc domain.cc epipolar.cc files.cc homography.cc image_files.cc logging.cc parallel.cc plot.cc process_memory.cc progress.cc subprocess.cc
  PUBLIC_LINK Threads::Threads)
target_compile_definitions(superncn_util PRIVATE SUPERNCN_SOURCE_PLOT_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/plot_csv.py")
install(PROGRAMS plot_csv.py DESTINATION share/superncn)

superncn_add_test(FOLDER util NAME command_main_test SRCS command_main_test.cc LINK superncn_util)
superncn_add_test(FOLDER util NAME files_test SRCS files_test.cc LINK superncn_util)
superncn_add_test(FOLDER util NAME homography_test SRCS homography_test.cc LINK superncn_util)
superncn_add_test(FOLDER util NAME image_files_test SRCS image_files_test.cc LINK superncn_util)
superncn_add_test(FOLDER util NAME progress_test SRCS progress_test.cc LINK superncn_util)
superncn_add_test(FOLDER util NAME logging_test SRCS logging_test.cc LINK superncn_util CLI11::CLI11)
superncn_add_test(FOLDER util NAME parse_arguments_test SRCS parse_arguments_test.cc LINK superncn_util CLI11::CLI11)
superncn_add_test(FOLDER util NAME parallel_test SRCS parallel_test.cc LINK superncn_util TIMEOUT 60)
superncn_add_test(FOLDER util NAME subprocess_test SRCS subprocess_test.cc LINK superncn_util TIMEOUT 60)
# matplotlib (Debian: python3-matplotlib) draws the plots.
superncn_add_test(FOLDER util NAME plot_test SRCS plot_test.cc LINK superncn_util TIMEOUT 60)
# ASan replaces malloc, whose free-list statistics (mallinfo2) the memory test reads.
if(NOT SUPERNCN_TORCH_FREE)
  superncn_add_test(FOLDER util NAME process_memory_test SRCS process_memory_test.cc LINK superncn_util)
endif()
