// Eigen's SSE path includes <mmintrin.h> (MMX), which emscripten does not provide: it uses
// nothing from it, so this empty header lets Eigen/Core compile with -msse2 under emcc.
#pragma once
