// The tinygltf implementation, compiled once (17 s) in this rarely touched file, with Draco
// decoding on and hidden visibility, because libdraco exports
// its own tinygltf symbols and a process linking both crashes otherwise.
#define TINYGLTF_IMPLEMENTATION
#include <tiny_gltf.h>
