// How a data-parallel run splits the training maps across ranks. A map (one env, all its drones) is the
// unit: its drones see each other, so a map never spans ranks. Rank r of N flies the contiguous maps
// [floor(r M / N), floor((r + 1) M / N)) of the M in sim.map.train: shards differ by at most one map, and
// N may be anything from 1 to M. Uneven shards need no weights: the trainer sums every sample's loss
// over all ranks and divides by the minibatch's total sample count, so each sample counts once, exactly
// as in a one-process run over all maps.
#pragma once

#include <stdexcept>
#include <string>

namespace dtppo::ppo {

struct MapShard {
  int begin = 0, end = 0;  // [begin, end) into TrainDef::maps
  int size() const { return end - begin; }
};

// Throws std::invalid_argument when the maps cannot give every rank at least one.
inline MapShard map_shard(int maps, int ranks, int rank) {
  if (ranks < 1 || rank < 0 || rank >= ranks) throw std::invalid_argument("map_shard: bad rank");
  if (maps < ranks)
    throw std::invalid_argument(
        "the " + std::to_string(maps) + " training maps (sim.map.train) cannot be split across " +
        std::to_string(ranks) + " ranks: every rank flies whole maps, so run at most " +
        std::to_string(maps) + " ranks or list more maps");
  const long m = maps;
  return {static_cast<int>(m * rank / ranks), static_cast<int>(m * (rank + 1) / ranks)};
}

}  // namespace dtppo::ppo
