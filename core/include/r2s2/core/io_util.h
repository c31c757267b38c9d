#pragma once
// File helpers: atomic writes (temporary file in the same directory, then rename) and whole-file reads.
#include <cstdint>
#include <string>
#include <vector>

namespace r2s2 {

// Writes bytes to path atomically: a crash leaves either the old file or the new one, never a torn file.
void write_file_atomic(const std::string& path, const void* data, std::size_t bytes);
void write_text_atomic(const std::string& path, const std::string& text);
// Throws an Error naming path when it does not exist, is a directory, or is not a regular file.
void require_regular_file(const std::string& path);
// Whole-file reads; refuse a directory or a missing file with an Error that names path.
std::string read_text_file(const std::string& path);
std::vector<std::uint8_t> read_binary_file(const std::string& path);
// Creates a directory and its parents; an existing directory is fine.
void make_directories(const std::string& path);
bool file_exists(const std::string& path);

}  // namespace r2s2
