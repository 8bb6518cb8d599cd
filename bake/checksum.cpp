#include "checksum.h"

#include "bake_error.h"

#include <openssl/evp.h>

#include <cstdio>
#include <memory>
#include <vector>

namespace clearroute::bake {
namespace {

struct MdDeleter {
  void operator()(EVP_MD_CTX* c) const { EVP_MD_CTX_free(c); }
};

std::string hex(const unsigned char* digest, unsigned int length) {
  static constexpr char kDigits[] = "0123456789abcdef";
  std::string s;
  for (unsigned int i = 0; i < length; ++i) {
    s += kDigits[digest[i] >> 4];
    s += kDigits[digest[i] & 15];
  }
  return s;
}

template <typename Feed>
std::string digest(Feed&& feed) {
  std::unique_ptr<EVP_MD_CTX, MdDeleter> ctx(EVP_MD_CTX_new());
  EVP_DigestInit_ex(ctx.get(), EVP_sha256(), nullptr);
  feed(ctx.get());
  unsigned char out[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  EVP_DigestFinal_ex(ctx.get(), out, &length);
  return hex(out, length);
}

}  // namespace

std::string sha256Stream(const std::function<std::size_t(unsigned char* buffer, std::size_t capacity)>& read) {
  return digest([&](EVP_MD_CTX* ctx) {
    std::vector<unsigned char> chunk(1 << 20);
    std::size_t n = 0;
    while ((n = read(chunk.data(), chunk.size())) > 0) EVP_DigestUpdate(ctx, chunk.data(), n);
  });
}

std::string sha256File(const std::filesystem::path& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) throw BakeError(ExitCode::InputMissing, "checksum", path.string(), "cannot be read");
  std::string result = sha256Stream([f](unsigned char* buffer, std::size_t capacity) { return std::fread(buffer, 1, capacity, f); });
  std::fclose(f);
  return result;
}

std::string sha256Text(std::string_view text) {
  return digest([&](EVP_MD_CTX* ctx) { EVP_DigestUpdate(ctx, text.data(), text.size()); });
}

}  // namespace clearroute::bake
