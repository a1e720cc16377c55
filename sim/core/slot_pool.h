// The free list of a pipeline's in-flight slots (tbb::parallel_pipeline with `tokens` tokens
// over as many reusable slots): the first stage takes a slot, the last gives it back. Never
// empty when taken, since the pipeline has no more tokens than slots.
#pragma once

#include <mutex>
#include <vector>

#include "sim/core/check.h"

namespace photongate {

template <class Slot>
class SlotPool {
  public:
    explicit SlotPool(std::vector<Slot>& slots) {
        for (Slot& s : slots) free_.push_back(&s);
    }
    Slot* take() {
        std::lock_guard lock(mutex_);
        PG_CHECK(!free_.empty());
        Slot* s = free_.back();
        free_.pop_back();
        return s;
    }
    void give(Slot* s) {
        std::lock_guard lock(mutex_);
        free_.push_back(s);
    }

  private:
    std::mutex mutex_;
    std::vector<Slot*> free_;
};

}  // namespace photongate
