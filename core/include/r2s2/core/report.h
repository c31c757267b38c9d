#pragma once
// A self-contained HTML report (headings, paragraphs, tables, images referenced by relative path), written
// atomically. Used by the main job and the evaluation commands so a reader opens one file in a browser.
#include <string>
#include <vector>

namespace r2s2 {

class HtmlReport {
 public:
  explicit HtmlReport(std::string title);
  void heading(const std::string& text, int level = 2);
  void paragraph(const std::string& text);
  void table(const std::vector<std::string>& header, const std::vector<std::vector<std::string>>& rows,
             const std::string& caption = "");
  // path is relative to the report file; images in one call sit side by side.
  void images(const std::vector<std::string>& paths, const std::vector<std::string>& captions);
  std::string html() const;
  void write(const std::string& path) const;
  // Relative image paths referenced so far (for checks that every image exists).
  const std::vector<std::string>& image_paths() const { return image_paths_; }

 private:
  std::string title_;
  std::string body_;
  std::vector<std::string> image_paths_;
};

std::string html_escape(const std::string& text);

}  // namespace r2s2
