#include "render/image_io.h"

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <ImfOutputFile.h>
#include <ImfStringAttribute.h>

#include <fcntl.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace palsim::render {

namespace {

// Makes the finished temporary file durable, then renames it into place: a crash or power loss can
// then leave a missing frame, never a renamed but empty one. Its pages are also dropped from the page
// cache: a sequence writes gigabytes of frames that nobody reads back soon. Measured on the default
// 60 s sequence (6.1 GB): 444 s with the frames left in the page cache, 395 s with this.
void commit(const std::string& tmp, const std::string& path) {
  const int fd = ::open(tmp.c_str(), O_RDONLY);
  if (fd < 0 || ::fdatasync(fd) != 0) {
    if (fd >= 0) ::close(fd);
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    throw ImageIoError(path + ": cannot flush the written file to disk");
  }
  ::posix_fadvise(fd, 0, 0, POSIX_FADV_DONTNEED);
  ::close(fd);
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw ImageIoError(path + ": cannot move the finished file into place");
  }
}

Imf::Header makeHeader(int width, int height, const std::string& quantity) {
  Imf::Header header(width, height);
  // RLE (lossless): measured on 1280x960 range maps of the built-in room, 16 ms and 2.87 MB per
  // file against 100 ms and 2.71 MB for ZIP (the float mantissas barely compress), so a sequence's
  // writer thread keeps up with the renderer.
  header.compression() = Imf::RLE_COMPRESSION;
  if (!quantity.empty()) header.insert("palsim_quantity", Imf::StringAttribute(quantity));
  return header;
}

// Writes an EXR through path + ".tmp": `fill(header, framebuffer)` declares the channels and their
// slices; the file is renamed into place only when complete.
template <class Fill>
void writeExrAtomically(const std::string& path, int width, int height, const std::string& quantity, Fill fill) {
  const std::string tmp = path + ".tmp";
  try {
    Imf::Header header = makeHeader(width, height, quantity);
    Imf::FrameBuffer fb;
    fill(header, fb);
    Imf::OutputFile file(tmp.c_str(), header);
    file.setFrameBuffer(fb);
    file.writePixels(height);
  } catch (const std::exception& e) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    throw ImageIoError(path + ": " + e.what());
  }
  commit(tmp, path);
}

}  // namespace

void writePng(const std::string& path, int width, int height, int channels, const std::vector<std::uint8_t>& pixels) {
  if ((channels != 1 && channels != 3) || pixels.size() != size_t(width) * height * channels)
    throw ImageIoError(path + ": expected " + std::to_string(width) + "x" + std::to_string(height) + "x1 or x3 pixels");
  cv::Mat img(height, width, channels == 1 ? CV_8UC1 : CV_8UC3, const_cast<std::uint8_t*>(pixels.data()));
  cv::Mat bgr;
  if (channels == 3) cv::cvtColor(img, bgr, cv::COLOR_RGB2BGR);
  // zlib's run-length strategy: 20 ms and 0.54 MB for a 1280x960 PAL frame against 29 ms and 0.57 MB
  // for the default strategy (measured; the images carry sensor noise, long matches are rare).
  const std::vector<int> params = {cv::IMWRITE_PNG_COMPRESSION, 3, cv::IMWRITE_PNG_STRATEGY, cv::IMWRITE_PNG_STRATEGY_RLE};
  std::vector<uchar> bytes;
  if (!cv::imencode(".png", channels == 3 ? bgr : img, bytes, params))
    throw ImageIoError(path + ": PNG encoding failed");
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) throw ImageIoError(path + ": cannot open for writing");
    f.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
    if (!f) throw ImageIoError(path + ": write failed");
  }
  commit(tmp, path);
}

void writeExr(const std::string& path, int width, int height, const std::vector<float>& values, const std::string& channel,
              const std::string& quantity) {
  if (values.size() != size_t(width) * height) throw ImageIoError(path + ": pixel count does not match the size");
  writeExrAtomically(path, width, height, quantity, [&](Imf::Header& header, Imf::FrameBuffer& fb) {
    header.channels().insert(channel, Imf::Channel(Imf::FLOAT));
    fb.insert(channel, Imf::Slice(Imf::FLOAT, (char*)values.data(), sizeof(float), sizeof(float) * width));
  });
}

void writeExrVector(const std::string& path, int width, int height, const std::vector<Eigen::Vector3f>& values,
                    const std::string& quantity) {
  if (values.size() != size_t(width) * height) throw ImageIoError(path + ": pixel count does not match the size");
  writeExrAtomically(path, width, height, quantity, [&](Imf::Header& header, Imf::FrameBuffer& fb) {
    const char* base = reinterpret_cast<const char*>(values.data());
    const size_t xs = sizeof(Eigen::Vector3f), ys = xs * width;
    const char* names[3] = {"R", "G", "B"};
    for (int c = 0; c < 3; ++c) {
      header.channels().insert(names[c], Imf::Channel(Imf::FLOAT));
      fb.insert(names[c], Imf::Slice(Imf::FLOAT, (char*)base + c * sizeof(float), xs, ys));
    }
  });
}

void writeExrIds(const std::string& path, int width, int height, const std::vector<std::uint32_t>& mesh_id,
                 const std::vector<std::uint32_t>& triangle_id) {
  if (mesh_id.size() != size_t(width) * height || triangle_id.size() != mesh_id.size())
    throw ImageIoError(path + ": pixel count does not match the size");
  writeExrAtomically(path, width, height, "primitive_id", [&](Imf::Header& header, Imf::FrameBuffer& fb) {
    const size_t xs = sizeof(std::uint32_t), ys = xs * width;
    header.channels().insert("mesh", Imf::Channel(Imf::UINT));
    header.channels().insert("triangle", Imf::Channel(Imf::UINT));
    fb.insert("mesh", Imf::Slice(Imf::UINT, (char*)mesh_id.data(), xs, ys));
    fb.insert("triangle", Imf::Slice(Imf::UINT, (char*)triangle_id.data(), xs, ys));
  });
}

std::vector<float> readExr(const std::string& path, int* width, int* height, const std::string& channel) {
  try {
    Imf::InputFile file(path.c_str());
    const Imath::Box2i dw = file.header().dataWindow();
    const int w = dw.max.x - dw.min.x + 1, h = dw.max.y - dw.min.y + 1;
    if (!file.header().channels().findChannel(channel))
      throw ImageIoError(path + ": no channel '" + channel + "'");
    std::vector<float> values(size_t(w) * h);
    Imf::FrameBuffer fb;
    fb.insert(channel, Imf::Slice(Imf::FLOAT, (char*)(values.data() - dw.min.x - size_t(dw.min.y) * w), sizeof(float),
                                  sizeof(float) * w));
    file.setFrameBuffer(fb);
    file.readPixels(dw.min.y, dw.max.y);
    *width = w;
    *height = h;
    return values;
  } catch (const ImageIoError&) {
    throw;
  } catch (const std::exception& e) {
    throw ImageIoError(path + ": " + e.what());
  }
}

}  // namespace palsim::render
