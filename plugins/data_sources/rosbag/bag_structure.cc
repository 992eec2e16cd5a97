#include "plugins/data_sources/rosbag/bag_structure.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdint>
#include <cstring>
#include <map>
#include <set>
#include <vector>

#include "core/util/error.h"

namespace vical {
namespace {

constexpr char kMagic[] = "#ROSBAG V2.0\n";
constexpr size_t kMagicSize = sizeof(kMagic) - 1;
constexpr uint64_t kMaxChunkBytes = 1ull << 30;
// Record headers are a few fields (a connection's, with its message definition, a few kilobytes).
constexpr uint64_t kMaxHeaderBytes = 16u << 20;
constexpr uint8_t kOpBagHeader = 0x03, kOpIndexData = 0x04, kOpChunk = 0x05,
                  kOpChunkInfo = 0x06, kOpConnection = 0x07;

// Reads parts of the file (only the record headers: the data is skipped, so a bag of any size is
// checked in little memory).
class File {
 public:
  explicit File(const std::string& path) : fd_(open(path.c_str(), O_RDONLY | O_CLOEXEC)) {
    struct stat st {};
    if (fd_ >= 0 && fstat(fd_, &st) == 0) size_ = static_cast<uint64_t>(st.st_size);
  }
  ~File() {
    if (fd_ >= 0) close(fd_);
  }
  File(const File&) = delete;
  File& operator=(const File&) = delete;
  bool ok() const { return fd_ >= 0; }
  uint64_t size() const { return size_; }
  bool Read(uint64_t at, size_t n, char* out) const {
    size_t done = 0;
    while (done < n) {
      const ssize_t got = pread(fd_, out + done, n - done, static_cast<off_t>(at + done));
      if (got <= 0) return false;
      done += static_cast<size_t>(got);
    }
    return true;
  }
  bool U32(uint64_t at, uint32_t* v) const {
    char b[4];
    if (!Read(at, 4, b)) return false;
    std::memcpy(v, b, 4);  // little-endian, as the format and x86 are
    return true;
  }

 private:
  int fd_ = -1;
  uint64_t size_ = 0;
};

struct Record {
  int op = -1;
  std::map<std::string, std::string> fields;  // raw values
  uint64_t data_at = 0, data_len = 0;
  // A little-endian integer field of `bytes` bytes; false when absent or of another size.
  bool Field(const std::string& name, size_t bytes, uint64_t* v) const {
    const auto it = fields.find(name);
    if (it == fields.end() || it->second.size() != bytes) return false;
    *v = 0;
    std::memcpy(v, it->second.data(), bytes);
    return true;
  }
};

// Reads the record at `at` within [at, end); returns false (with `why`) when it does not fit.
bool ReadRecord(const File& f, uint64_t at, uint64_t end, Record* r, std::string* why) {
  uint32_t header_len = 0;
  if (end - at < 4 || !f.U32(at, &header_len)) return *why = "a record's header length is cut off", false;
  if (header_len > end - at - 4)
    return *why = "a record header of " + std::to_string(header_len) + " bytes is longer than the file", false;
  if (header_len > kMaxHeaderBytes)
    return *why = "a record header of " + std::to_string(header_len) + " bytes (more than 16 MiB)", false;
  std::vector<char> h(header_len);
  if (!f.Read(at + 4, header_len, h.data())) return *why = "the file cannot be read", false;
  for (size_t p = 0; p < h.size();) {
    if (h.size() - p < 4) return *why = "a header field's length is cut off", false;
    uint32_t field_len;
    std::memcpy(&field_len, h.data() + p, 4);
    p += 4;
    if (field_len > h.size() - p) return *why = "a header field is longer than its header", false;
    const char* field = h.data() + p;
    const void* eq = std::memchr(field, '=', field_len);
    if (!eq) return *why = "a header field without '='", false;
    const std::string name(field, static_cast<const char*>(eq));
    const char* value = static_cast<const char*>(eq) + 1;
    const size_t value_len = field_len - name.size() - 1;
    if (name == "op" && value_len == 1) r->op = static_cast<uint8_t>(value[0]);
    r->fields[name].assign(value, value_len);
    p += field_len;
  }
  const uint64_t header_end = at + 4 + header_len;
  uint32_t data_len = 0;
  if (end - header_end < 4 || !f.U32(header_end, &data_len)) return *why = "a record's data length is cut off", false;
  if (data_len > end - header_end - 4)
    return *why = "record data of " + std::to_string(data_len) + " bytes is longer than the file", false;
  r->data_at = header_end + 4;
  r->data_len = data_len;
  return true;
}

}  // namespace

void CheckBagStructure(const std::string& path) {
  const File f(path);
  if (!f.ok()) VICAL_THROW(path << ": cannot be opened");
  char magic[kMagicSize];
  if (f.size() < kMagicSize || !f.Read(0, kMagicSize, magic) || std::memcmp(magic, kMagic, kMagicSize) != 0)
    VICAL_THROW(path << ": cannot be read as a ROS1 bag (version 2.0): it does not start with '#ROSBAG V2.0'");
  auto fail = [&](uint64_t at, const std::string& why) {
    VICAL_THROW(path << ": cannot be read as a ROS1 bag: damaged at byte " << at << ": " << why
                     << "; a recording cut short can often be repaired with `rosbag reindex`");
  };
  // Pass 1: every top-level record fits the file; chunks' records fit their chunk.
  std::string why;
  std::map<uint64_t, Record> records;             // top-level, by position
  std::map<uint64_t, std::set<uint64_t>> inner;   // uncompressed chunk -> its records' offsets in its data
  for (uint64_t at = kMagicSize; at < f.size();) {
    Record r;
    if (!ReadRecord(f, at, f.size(), &r, &why)) fail(at, why);
    if (r.op == kOpChunk) {
      uint64_t size = 0;
      if (!r.Field("size", 4, &size)) fail(at, "a chunk without its uncompressed size");
      if (r.fields["compression"] == "none") {
        if (size != r.data_len) fail(at, "an uncompressed chunk whose size is not its data's");
        for (uint64_t in_chunk = r.data_at; in_chunk < r.data_at + r.data_len;) {
          Record rec;
          if (!ReadRecord(f, in_chunk, r.data_at + r.data_len, &rec, &why)) fail(in_chunk, why);
          inner[at].insert(in_chunk - r.data_at);
          in_chunk = rec.data_at + rec.data_len;
        }
      } else if (size > kMaxChunkBytes) {
        fail(at, "a compressed chunk claims " + std::to_string(size) + " bytes uncompressed (more than 1 GiB)");
      }
    }
    const uint64_t next = r.data_at + r.data_len;
    records.emplace(at, std::move(r));
    at = next;
  }
  // Pass 2: the positions the index gives point at records of the right kind, and the counts it
  // gives match the data (librosbag-storage seeks to them and reads what it finds there).
  const auto header = records.find(kMagicSize);
  if (header == records.end() || header->second.op != kOpBagHeader) fail(kMagicSize, "the bag header record is missing");
  uint64_t index_pos = 0, conn_count = 0, chunk_count = 0;
  if (!header->second.Field("index_pos", 8, &index_pos) || !header->second.Field("conn_count", 4, &conn_count) ||
      !header->second.Field("chunk_count", 4, &chunk_count))
    fail(kMagicSize, "the bag header lacks index_pos, conn_count or chunk_count");
  if (index_pos == 0) return;  // not indexed: librosbag-storage refuses it with its own message
  auto it = records.find(index_pos);
  if (it == records.end()) fail(kMagicSize, "the index position " + std::to_string(index_pos) + " is not a record");
  for (uint64_t k = 0; k < conn_count + chunk_count; ++k, ++it) {
    if (it == records.end()) fail(index_pos, "the index lists more connections and chunks than follow it");
    const int expected = k < conn_count ? kOpConnection : kOpChunkInfo;
    if (it->second.op != expected) fail(it->first, "the index holds a record of another kind");
    if (expected != kOpChunkInfo) continue;
    uint64_t chunk_pos = 0, count = 0;
    if (!it->second.Field("chunk_pos", 8, &chunk_pos) || !it->second.Field("count", 4, &count) ||
        it->second.data_len != 8 * count)
      fail(it->first, "a chunk info record without chunk_pos, or with a count its data does not hold");
    auto chunk = records.find(chunk_pos);
    if (chunk == records.end() || chunk->second.op != kOpChunk)
      fail(it->first, "a chunk info record points at " + std::to_string(chunk_pos) + ", which is not a chunk");
    uint64_t chunk_size = 0;
    chunk->second.Field("size", 4, &chunk_size);
    // The chunk's index records follow it, one per connection in it; their entries point at the
    // chunk's message records (known for an uncompressed chunk, else only within its size).
    const auto in = inner.find(chunk_pos);
    auto index = std::next(chunk);
    for (uint64_t c = 0; c < count; ++c, ++index) {
      if (index == records.end() || index->second.op != kOpIndexData)
        fail(chunk_pos, "a chunk is not followed by the index records its chunk info announces");
      uint64_t entries = 0;
      if (!index->second.Field("count", 4, &entries) || index->second.data_len != 12 * entries)
        fail(index->first, "an index record with a count its data does not hold");
      for (uint64_t e = 0; e < entries; ++e) {
        char entry[12];
        if (!f.Read(index->second.data_at + 12 * e, 12, entry)) fail(index->first, "the file cannot be read");
        uint32_t offset;
        std::memcpy(&offset, entry + 8, 4);
        if (in != inner.end() ? in->second.count(offset) == 0 : offset >= chunk_size)
          fail(index->first, "an index entry points outside its chunk's messages");
      }
    }
  }
}

}  // namespace vical
