// glTF test inputs made in code: shared by test_formats, test_hostile and the fuzzers' seed
// generator (tests/fuzz/gen_fuzz_corpus.cpp).
#pragma once

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace mocast::test {

// Standard base64 with padding (for data: URIs).
inline std::string base64(const std::vector<uint8_t>& data) {
  static const char* alphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (size_t i = 0; i < data.size(); i += 3) {
    uint32_t n = uint32_t(data[i]) << 16;
    if (i + 1 < data.size()) n |= uint32_t(data[i + 1]) << 8;
    if (i + 2 < data.size()) n |= data[i + 2];
    out += alphabet[(n >> 18) & 63];
    out += alphabet[(n >> 12) & 63];
    out += i + 1 < data.size() ? alphabet[(n >> 6) & 63] : '=';
    out += i + 2 < data.size() ? alphabet[n & 63] : '=';
  }
  return out;
}

// One triangle with one morph target (+x) and a LINEAR weights animation with keys at 0 and
// `last_key` seconds (weights 0, 1), the buffer in a data: URI.
inline nlohmann::json one_target_morph_gltf(float last_key) {
  std::vector<float> floats = {0, 0, 0, 1, 0, 0, 0, 1, 0,  // base
                               1, 0, 0, 1, 0, 0, 1, 0, 0,  // target
                               0, last_key,                // times
                               0, 1};                      // weights
  std::vector<uint8_t> bytes(floats.size() * 4);
  std::memcpy(bytes.data(), floats.data(), bytes.size());
  nlohmann::json j;
  j["asset"] = {{"version", "2.0"}};
  j["buffers"] = {{{"byteLength", bytes.size()}, {"uri", "data:application/octet-stream;base64," + base64(bytes)}}};
  j["bufferViews"] = {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", 72}},
                      {{"buffer", 0}, {"byteOffset", 72}, {"byteLength", 16}}};
  auto vec3 = [](int offset) {
    return nlohmann::json{{"bufferView", 0}, {"byteOffset", offset}, {"componentType", 5126},
                          {"count", 3},      {"type", "VEC3"},       {"min", {0, 0, 0}},
                          {"max", {1, 1, 0}}};
  };
  j["accessors"] = {vec3(0), vec3(36),
                    {{"bufferView", 1}, {"byteOffset", 0}, {"componentType", 5126}, {"count", 2},
                     {"type", "SCALAR"}, {"min", {0}}, {"max", {last_key}}},
                    {{"bufferView", 1}, {"byteOffset", 8}, {"componentType", 5126}, {"count", 2}, {"type", "SCALAR"}}};
  j["meshes"] = {{{"primitives", {{{"attributes", {{"POSITION", 0}}}, {"targets", {{{"POSITION", 1}}}}}}}}};
  j["nodes"] = {{{"mesh", 0}}};
  j["scenes"] = {{{"nodes", {0}}}};
  j["animations"] = {{{"channels", {{{"sampler", 0}, {"target", {{"node", 0}, {"path", "weights"}}}}}},
                      {"samplers", {{{"input", 2}, {"output", 3}, {"interpolation", "LINEAR"}}}}}};
  return j;
}

// A .glb holding `json` as its only chunk (padded with spaces to 4 bytes).
inline std::string glb_of(std::string json) {
  while (json.size() % 4 != 0) json += ' ';
  std::string out = "glTF";
  auto u32 = [&out](uint32_t v) {
    for (int i = 0; i < 4; ++i) out += char((v >> (8 * i)) & 0xFF);
  };
  u32(2);
  u32(uint32_t(12 + 8 + json.size()));
  u32(uint32_t(json.size()));
  out += "JSON";
  return out + json;
}

}  // namespace mocast::test
