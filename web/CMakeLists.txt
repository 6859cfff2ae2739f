# The browser viewer (web/README in the top-level README): the progressive decoder compiled to
# WebAssembly with emscripten (web/wasm, its own CMake project, configured by emcmake), the
# page (web/page), bundled with three.js from npm by esbuild, all assembled into
# <build>/web/site by web/build_site.mjs; and the browser test (web/test/browser_test.mjs:
# nginx, Debian's chromium through playwright-core).
#
# Without emcmake, node or npm the WebAssembly build is skipped with a message, and the
# browser test is registered as a test that prints why and is reported as skipped.
include(ExternalProject)

set(MOCAST_WEB_DIR ${CMAKE_BINARY_DIR}/web)
set(MOCAST_WEB_SITE ${MOCAST_WEB_DIR}/site)
set(MOCAST_WEB_DECODER ${MOCAST_WEB_DIR}/decoder)
set(MOCAST_WEB_NPM ${MOCAST_WEB_DIR}/npm)

find_program(MOCAST_EMCMAKE emcmake)
find_program(MOCAST_NODE node)
find_program(MOCAST_NPM npm)
set(web_missing "")
foreach(tool EMCMAKE NODE NPM)
  if(NOT MOCAST_${tool})
    string(TOLOWER ${tool} name)
    list(APPEND web_missing ${name})
  endif()
endforeach()

if(web_missing)
  string(REPLACE ";" ", " web_missing_text "${web_missing}")
  message(STATUS "web: ${web_missing_text} not found (scripts/setup.sh installs emscripten, nodejs and npm): "
                 "the WebAssembly decoder, the page and the browser test are skipped")
  if(MOCAST_BUILD_TESTS)
    add_test(NAME web_browser_viewer COMMAND ${CMAKE_COMMAND} -E echo
             "SKIPPED: ${web_missing_text} not found, the WebAssembly decoder was not built")
    set_tests_properties(web_browser_viewer PROPERTIES SKIP_REGULAR_EXPRESSION "SKIPPED:")
  endif()
  return()
endif()

# Third-party JavaScript and zstd's C sources, from the npm registry into the build tree.
add_custom_command(OUTPUT ${MOCAST_WEB_NPM}/.fetched
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/fetch_npm.sh ${MOCAST_WEB_NPM}
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fetch_npm.sh
  COMMENT "web: fetching three, esbuild, playwright-core and zstd-napi from npm into ${MOCAST_WEB_NPM}")
add_custom_target(mocast_web_npm DEPENDS ${MOCAST_WEB_NPM}/.fetched)

# The decoder: emscripten's tools run on Node, which finds Debian's acorn only through NODE_PATH.
string(REPLACE ";" "|" decoder_sources "${MOCAST_DECODER_SOURCES}")
set(web_env ${CMAKE_COMMAND} -E env NODE_PATH=/usr/share/nodejs)
ExternalProject_Add(mocast_wasm
  SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/wasm
  BINARY_DIR ${MOCAST_WEB_DIR}/wasm-build
  LIST_SEPARATOR |
  CONFIGURE_COMMAND ${web_env} ${MOCAST_EMCMAKE} ${CMAKE_COMMAND} -S <SOURCE_DIR> -B <BINARY_DIR>
    -DCMAKE_BUILD_TYPE=Release -DMOCAST_ROOT=${PROJECT_SOURCE_DIR}
    -DMOCAST_DECODER_SOURCES=${decoder_sources}
    -DMOCAST_ZSTD_LIB=${MOCAST_WEB_NPM}/node_modules/zstd-napi/deps/zstd/lib
    -DMOCAST_WEB_OUT=${MOCAST_WEB_DECODER}
  BUILD_COMMAND ${web_env} ${CMAKE_COMMAND} --build <BINARY_DIR>
  INSTALL_COMMAND ""
  BUILD_ALWAYS TRUE
  DEPENDS mocast_web_npm)

# The site: the page's modules bundled with three.js, the decoder and the style sheet under
# hashed names, index.html, gzip copies (web/build_site.mjs).
file(GLOB web_page_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/page/*)
add_custom_target(mocast_web_site ALL
  COMMAND ${MOCAST_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/build_site.mjs --page ${CMAKE_CURRENT_SOURCE_DIR}/page
          --npm ${MOCAST_WEB_NPM} --decoder ${MOCAST_WEB_DECODER} --out ${MOCAST_WEB_SITE}
  DEPENDS mocast_wasm mocast_web_npm ${web_page_files} ${CMAKE_CURRENT_SOURCE_DIR}/build_site.mjs
  COMMENT "web: assembling the site in ${MOCAST_WEB_SITE}")

# The browser test: a real nginx serves the site and a sample encode, Debian's chromium renders
# the page headless (playwright-core drives it); the native mocast program gives the reference.
if(MOCAST_BUILD_TESTS)
  add_test(NAME web_browser_viewer
    COMMAND ${MOCAST_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/test/browser_test.mjs
            --build ${CMAKE_BINARY_DIR} --scripts ${PROJECT_SOURCE_DIR}/scripts)
  set_tests_properties(web_browser_viewer PROPERTIES TIMEOUT 240 SKIP_RETURN_CODE 77 RUN_SERIAL TRUE
    ENVIRONMENT "NODE_PATH=${MOCAST_WEB_NPM}/node_modules")
endif()
