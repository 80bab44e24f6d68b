#include "ddpg/replay_buffer.h"

#include <algorithm>
#include <cstring>
#include <stdexcept>

#include "safetensors/safetensors.h"

namespace dtppo::ddpg {

ReplayBuffer::ReplayBuffer(long capacity, int drones, int row, int act_dim)
    : capacity_(capacity), drones_(drones), row_(row), act_dim_(act_dim) {
  if (capacity <= 0 || drones <= 0 || row <= 0 || act_dim <= 0)
    throw std::invalid_argument("ReplayBuffer: capacity, drones, row and act_dim must be positive");
  const std::size_t n = static_cast<std::size_t>(capacity) * static_cast<std::size_t>(drones);
  rows_.assign(n * static_cast<std::size_t>(row), 0.0f);
  next_.assign(n * static_cast<std::size_t>(row), 0.0f);
  act_.assign(n * static_cast<std::size_t>(act_dim), 0.0f);
  teacher_.assign(n * static_cast<std::size_t>(act_dim), 0.0f);
  goal_.assign(n * 3, 0.0f);
  rew_.assign(n, 0.0f);
  flags_.assign(n, 0);
  prev_.assign(static_cast<std::size_t>(capacity), -1);
  ep_step_.assign(static_cast<std::size_t>(capacity), 0);
}

long ReplayBuffer::add(std::int64_t prev_serial, int ep_step) {
  const long k = head_;
  prev_[static_cast<std::size_t>(k)] = prev_serial;
  ep_step_[static_cast<std::size_t>(k)] = ep_step;
  ++added_;
  head_ = (head_ + 1) % capacity_;
  if (size_ < capacity_) ++size_;
  return k;
}

void ReplayBuffer::sample(std::uint64_t& rng, int n, std::vector<long>& out) const {
  if (size_ == 0) throw std::logic_error("ReplayBuffer::sample: the buffer is empty");
  out.resize(static_cast<std::size_t>(n));
  for (auto& k : out) k = static_cast<long>(formats::splitmix64(rng) % static_cast<std::uint64_t>(size_));
}

namespace {

template <class V>
formats::StTensor raw_tensor(const std::string& name, formats::StDtype dt, std::vector<std::int64_t> shape,
                             const V& v, std::size_t count) {
  formats::StTensor t;
  t.name = name;
  t.dtype = dt;
  t.shape = std::move(shape);
  const std::size_t bytes = count * sizeof(v[0]);
  t.data.resize(bytes);
  if (bytes > 0) std::memcpy(t.data.data(), v.data(), bytes);
  return t;
}

template <class V>
void read_raw(const std::vector<formats::StTensor>& in, const std::string& name, formats::StDtype dt,
              std::size_t count, V& v) {
  for (const auto& t : in)
    if (t.name == name) {
      if (t.dtype != dt || t.data.size() != count * sizeof(v[0]))
        throw std::runtime_error("replay buffer: tensor " + name + " does not match the buffer's shape");
      if (count > 0) std::memcpy(v.data(), t.data.data(), t.data.size());
      return;
    }
  throw std::runtime_error("replay buffer: tensor " + name + " is missing");
}

}  // namespace

void ReplayBuffer::to_tensors(const std::string& p, std::vector<formats::StTensor>& out) const {
  using formats::StDtype;
  const std::size_t n = static_cast<std::size_t>(size_) * static_cast<std::size_t>(drones_);
  const std::int64_t S = size_, N = drones_;
  out.push_back(
      raw_tensor(p + "rows", StDtype::F32, {S, N, row_}, rows_, n * static_cast<std::size_t>(row_)));
  out.push_back(
      raw_tensor(p + "next_rows", StDtype::F32, {S, N, row_}, next_, n * static_cast<std::size_t>(row_)));
  out.push_back(
      raw_tensor(p + "action", StDtype::F32, {S, N, act_dim_}, act_, n * static_cast<std::size_t>(act_dim_)));
  out.push_back(raw_tensor(p + "teacher", StDtype::F32, {S, N, act_dim_}, teacher_,
                           n * static_cast<std::size_t>(act_dim_)));
  out.push_back(raw_tensor(p + "goal", StDtype::F32, {S, N, 3}, goal_, n * 3));
  out.push_back(raw_tensor(p + "reward", StDtype::F32, {S, N}, rew_, n));
  out.push_back(raw_tensor(p + "flags", StDtype::U8, {S, N}, flags_, n));
  out.push_back(raw_tensor(p + "prev", StDtype::I64, {S}, prev_, static_cast<std::size_t>(size_)));
  out.push_back(raw_tensor(p + "ep_step", StDtype::I32, {S}, ep_step_, static_cast<std::size_t>(size_)));
}

void ReplayBuffer::from_tensors(const std::string& p, const std::vector<formats::StTensor>& in, long size,
                                long head, std::int64_t added) {
  using formats::StDtype;
  if (size < 0 || size > capacity_ || head < 0 || head >= capacity_ || (size < capacity_ && head != size) ||
      added < size || added % capacity_ != head)
    throw std::runtime_error("replay buffer: size " + std::to_string(size) + " / head " +
                             std::to_string(head) + " do not fit a buffer of " + std::to_string(capacity_));
  const std::size_t n = static_cast<std::size_t>(size) * static_cast<std::size_t>(drones_);
  read_raw(in, p + "rows", StDtype::F32, n * static_cast<std::size_t>(row_), rows_);
  read_raw(in, p + "next_rows", StDtype::F32, n * static_cast<std::size_t>(row_), next_);
  read_raw(in, p + "action", StDtype::F32, n * static_cast<std::size_t>(act_dim_), act_);
  read_raw(in, p + "teacher", StDtype::F32, n * static_cast<std::size_t>(act_dim_), teacher_);
  read_raw(in, p + "goal", StDtype::F32, n * 3, goal_);
  read_raw(in, p + "reward", StDtype::F32, n, rew_);
  read_raw(in, p + "flags", StDtype::U8, n, flags_);
  bool links = false;
  for (const auto& t : in) links = links || t.name == p + "prev";
  if (links) {
    read_raw(in, p + "prev", StDtype::I64, static_cast<std::size_t>(size), prev_);
    read_raw(in, p + "ep_step", StDtype::I32, static_cast<std::size_t>(size), ep_step_);
  } else {
    std::fill(prev_.begin(), prev_.end(), -1);
    std::fill(ep_step_.begin(), ep_step_.end(), 0);
  }
  size_ = size;
  head_ = head;
  added_ = added;
}

// One field of the buffer: its storage, bytes per joint transition, dtype, per-transition shape.
struct ReplayBuffer::Field {
  const char* name;
  std::uint8_t* data;
  std::size_t bytes;
  formats::StDtype dtype;
  std::vector<std::int64_t> shape;
};

std::vector<ReplayBuffer::Field> ReplayBuffer::fields() {
  using formats::StDtype;
  const std::size_t N = static_cast<std::size_t>(drones_), R = static_cast<std::size_t>(row_),
                    A = static_cast<std::size_t>(act_dim_);
  const std::int64_t Ni = drones_;
  auto u8 = [](auto& v) { return reinterpret_cast<std::uint8_t*>(v.data()); };
  return {{"rows", u8(rows_), N * R * 4, StDtype::F32, {Ni, row_}},
          {"next_rows", u8(next_), N * R * 4, StDtype::F32, {Ni, row_}},
          {"action", u8(act_), N * A * 4, StDtype::F32, {Ni, act_dim_}},
          {"teacher", u8(teacher_), N * A * 4, StDtype::F32, {Ni, act_dim_}},
          {"goal", u8(goal_), N * 3 * 4, StDtype::F32, {Ni, 3}},
          {"reward", u8(rew_), N * 4, StDtype::F32, {Ni}},
          {"flags", u8(flags_), N, StDtype::U8, {Ni}},
          {"prev", u8(prev_), 8, StDtype::I64, {}},
          {"ep_step", u8(ep_step_), 4, StDtype::I32, {}}};
}

void ReplayBuffer::write_range(const std::string& p, std::int64_t first, std::int64_t end,
                               std::vector<formats::StTensor>& out) const {
  using formats::StDtype;
  if (first > end || first < added_ - size_ || end > added_)
    throw std::logic_error("ReplayBuffer::write_range: serials outside the held ones");
  // fields() hands out writable pointers; here they are only read
  for (const Field& f : const_cast<ReplayBuffer&>(*this).fields()) {
    formats::StTensor t;
    t.name = p + f.name;
    t.dtype = f.dtype;
    t.shape = {end - first};
    t.shape.insert(t.shape.end(), f.shape.begin(), f.shape.end());
    t.data.resize(static_cast<std::size_t>(end - first) * f.bytes);
    for (std::int64_t sn = first; sn < end; ++sn)
      std::memcpy(t.data.data() + static_cast<std::size_t>(sn - first) * f.bytes,
                  f.data + static_cast<std::size_t>(sn % capacity_) * f.bytes, f.bytes);
    out.push_back(std::move(t));
  }
}

void ReplayBuffer::read_range(const std::string& p, const std::vector<formats::StTensor>& in,
                              std::int64_t first, std::int64_t end, std::int64_t added) {
  using formats::StDtype;
  if (first < 0 || first > end || end > added)
    throw std::runtime_error("replay buffer: a segment's serials [" + std::to_string(first) + ", " +
                             std::to_string(end) + ") do not fit " + std::to_string(added) + " added");
  for (const Field& f : fields()) {
    const formats::StTensor* t = nullptr;
    for (const auto& x : in)
      if (x.name == p + f.name) t = &x;
    if (!t) throw std::runtime_error("replay buffer: tensor " + p + f.name + " is missing");
    if (t->dtype != f.dtype || t->data.size() != static_cast<std::size_t>(end - first) * f.bytes)
      throw std::runtime_error("replay buffer: tensor " + p + f.name + " does not match the buffer's shape");
    for (std::int64_t sn = std::max(first, added - capacity_); sn < end; ++sn)
      std::memcpy(f.data + static_cast<std::size_t>(sn % capacity_) * f.bytes,
                  t->data.data() + static_cast<std::size_t>(sn - first) * f.bytes, f.bytes);
  }
}

void ReplayBuffer::set_counts(long size, long head, std::int64_t added) {
  if (size < 0 || size > capacity_ || head < 0 || head >= capacity_ || (size < capacity_ && head != size) ||
      added < size || added % capacity_ != head || (size < capacity_ && added != size))
    throw std::runtime_error("replay buffer: size " + std::to_string(size) + " / head " +
                             std::to_string(head) + " / added " + std::to_string(added) +
                             " do not fit a buffer of " + std::to_string(capacity_));
  size_ = size;
  head_ = head;
  added_ = added;
}

std::uint64_t ReplayBuffer::hash() const {
  const std::size_t n = static_cast<std::size_t>(size_) * static_cast<std::size_t>(drones_);
  std::uint64_t h = formats::kFnv1aOffset;
  h = formats::fnv1a64(h, rows_.data(), n * static_cast<std::size_t>(row_) * sizeof(float));
  h = formats::fnv1a64(h, next_.data(), n * static_cast<std::size_t>(row_) * sizeof(float));
  h = formats::fnv1a64(h, act_.data(), n * static_cast<std::size_t>(act_dim_) * sizeof(float));
  h = formats::fnv1a64(h, teacher_.data(), n * static_cast<std::size_t>(act_dim_) * sizeof(float));
  h = formats::fnv1a64(h, goal_.data(), n * 3 * sizeof(float));
  h = formats::fnv1a64(h, rew_.data(), n * sizeof(float));
  h = formats::fnv1a64(h, flags_.data(), n);
  h = formats::fnv1a64(h, &size_, sizeof size_);
  h = formats::fnv1a64(h, &head_, sizeof head_);
  h = formats::fnv1a64(h, prev_.data(), static_cast<std::size_t>(size_) * sizeof(std::int64_t));
  h = formats::fnv1a64(h, ep_step_.data(), static_cast<std::size_t>(size_) * sizeof(std::int32_t));
  h = formats::fnv1a64(h, &added_, sizeof added_);
  return h;
}

}  // namespace dtppo::ddpg
