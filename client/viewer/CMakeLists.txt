# The viewer, in two layers:
# - mocast_viewer_core: sources (file, network), the decode worker and the refinement logic
#   behind the Renderer interface. No GL and no window, so tests/test_viewer.cpp runs it against
#   MockRenderer anywhere.
# - mocast-view: the program: GLFW window, OpenGL 3.3 core renderer, Dear ImGui panel.

add_library(mocast_viewer_core STATIC
  camera.cpp decode_worker.cpp file_source.cpp network_source.cpp viewer_app.cpp)
target_link_libraries(mocast_viewer_core PUBLIC mocast_client_lib mocast_codec mocast_common Threads::Threads)

find_package(glfw3 3.3 REQUIRED)
find_package(OpenGL REQUIRED)
pkg_check_modules(IMGUI REQUIRED IMPORTED_TARGET imgui)
pkg_check_modules(STB REQUIRED IMPORTED_TARGET stb)

add_executable(mocast-view main.cpp gl_loader.cpp gl_renderer.cpp window.cpp panel.cpp image.cpp)
target_compile_definitions(mocast-view PRIVATE MOCAST_VERSION="${PROJECT_VERSION}")
target_link_libraries(mocast-view PRIVATE mocast_viewer_core glfw OpenGL::GL PkgConfig::IMGUI
  PkgConfig::STB CLI11::CLI11)

if(MOCAST_BUILD_TESTS)
  # tests/CMakeLists.txt makes one executable per tests/test_*.cpp linked with the codec only
  # and is added after this directory, so the viewer test gets the viewer core at the end of
  # configuration, once its target exists.
  cmake_language(DEFER DIRECTORY ${PROJECT_SOURCE_DIR} CALL _mocast_link_viewer_test)
  function(_mocast_link_viewer_test)
    if(TARGET test_viewer)
      target_link_libraries(test_viewer PRIVATE mocast_viewer_core)
      target_compile_definitions(test_viewer PRIVATE MOCAST_HAVE_VIEWER=1)
      if(TARGET mocast_server_lib)  # the network source against an in-process server
        target_link_libraries(test_viewer PRIVATE mocast_server_lib)
        target_compile_definitions(test_viewer PRIVATE MOCAST_HAVE_SERVER=1)
      endif()
    endif()
  endfunction()

  # The real program in a real window (Xvfb + Mesa): screenshots after the base packet, after
  # some and after all chunks, compared with a one-shot full decode; also over loopback from
  # mocast-server. Skipped (exit 77) without xvfb-run. Registered in the top directory at the
  # end of configuration, where testing is enabled (this directory is added before that).
  cmake_language(DEFER DIRECTORY ${PROJECT_SOURCE_DIR} CALL _mocast_viewer_screenshot_test)
  function(_mocast_viewer_screenshot_test)
    add_test(NAME viewer_screenshots
      COMMAND /bin/sh ${PROJECT_SOURCE_DIR}/tests/viewer_screenshot_test.sh
              $<TARGET_FILE:mocast-view> $<TARGET_FILE:mocast> ${PROJECT_BINARY_DIR}/client/viewer/screenshot-test
              $<$<TARGET_EXISTS:mocast-server>:$<TARGET_FILE:mocast-server>>)
    set_tests_properties(viewer_screenshots PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600 LABELS viewer)
  endfunction()
endif()
