// The stream policy every sender and receiver shares (codec/stream_policy.h): the order of the
// end rules, Continue, the byte budget and the token bucket's pacing, without any network.
#include <catch2/catch.hpp>

#include <vector>

#include "codec/stream_policy.h"

using namespace mocast;

namespace {

// Runs `run` to its end with payloads of `size` bytes each; returns the payloads sent.
std::vector<uint32_t> play(StreamRun& run, uint64_t size) {
  std::vector<uint32_t> sent;
  for (int guard = 0; guard < 1000 && run.next([&](uint32_t) { return size; }) == StreamEnd::kNone; ++guard) {
    sent.push_back(run.next_chunk());
    run.sent(size);
  }
  return sent;
}

}  // namespace

TEST_CASE("stream policy: complete, quality and budget end a run at a payload boundary") {
  StreamRun all(5, {}, 0);
  all.set_kg_after({10, 5, 2, 1, 0.5f});
  CHECK(play(all, 100) == std::vector<uint32_t>{0, 1, 2, 3, 4});
  CHECK(all.end_reason() == StreamEnd::kComplete);
  CHECK(all.bytes_sent() == 500);
  CHECK_FALSE(all.active());

  StreamRun quality(5, StreamLimits{2.0, 0}, 0);
  quality.set_kg_after({10, 5, 2, 1, 0.5f});
  CHECK(play(quality, 100) == std::vector<uint32_t>{0, 1, 2});  // payload 2 meets 2 %
  CHECK(quality.end_reason() == StreamEnd::kQualityReached);

  StreamRun budget(5, StreamLimits{0, 350}, 0);
  CHECK(play(budget, 100) == std::vector<uint32_t>{0, 1, 2});  // a fourth would make 400 > 350
  CHECK(budget.end_reason() == StreamEnd::kBudgetReached);
  CHECK(budget.bytes_sent() <= 350);

  StreamRun none_fits(5, StreamLimits{0, 99}, 0);
  CHECK(play(none_fits, 100).empty());
  CHECK(none_fits.end_reason() == StreamEnd::kBudgetReached);

  // A KG table not known yet (a range client before the base arrived) never meets a target.
  StreamRun unknown(3, StreamLimits{50, 0}, 0);
  CHECK(play(unknown, 1) == std::vector<uint32_t>{0, 1, 2});
}

TEST_CASE("stream policy: stop wins over the other rules, Continue sends one payload before the target applies") {
  StreamRun run(6, StreamLimits{3.0, 0}, 0);
  run.set_kg_after({10, 4, 2, 1, 0.5f, 0.2f});
  CHECK(run.next([](uint32_t) { return 1; }) == StreamEnd::kNone);
  run.sent(1);
  run.request_stop();
  CHECK(run.next([](uint32_t) { return 1; }) == StreamEnd::kStopped);
  CHECK(run.next_chunk() == 1);
  // Continue: the target is met after payload 2, but payload 1 goes first.
  run.continue_run();
  CHECK(play(run, 1) == std::vector<uint32_t>{1, 2});
  CHECK(run.end_reason() == StreamEnd::kQualityReached);
  // Continue again: one more payload although the target is met, then the rule ends it again.
  run.continue_run();
  CHECK(play(run, 1) == std::vector<uint32_t>{3});
  // A Stop cancelled before the boundary does nothing.
  run.limits().target_kg = 0;
  run.continue_run();
  run.request_stop();
  run.cancel_stop();
  CHECK(play(run, 1) == std::vector<uint32_t>{4, 5});
  CHECK(run.end_reason() == StreamEnd::kComplete);
  CHECK(stream_end_name(run.end_reason()) == std::string("complete"));
}

TEST_CASE("stream policy: a resumed run applies the target to the payload the client holds") {
  StreamRun resumed(5, StreamLimits{2.0, 0}, 3);
  resumed.set_kg_after({10, 5, 2, 1, 0.5f});
  CHECK(play(resumed, 1).empty());  // payload 2, already held, meets the target
  CHECK(resumed.end_reason() == StreamEnd::kQualityReached);
  StreamRun at_end(5, {}, 5);
  CHECK(play(at_end, 1).empty());
  CHECK(at_end.end_reason() == StreamEnd::kComplete);
}

TEST_CASE("stream policy: the token bucket holds the rate whatever the slice sizes") {
  TokenBucket b;
  b.set_rate(1000, 100, 0.0);  // 1000 B/s, bursts of 100 B
  CHECK(b.wait_for(100, 0.0) == 0);
  b.take(100, 0.0);
  CHECK(b.wait_for(100, 0.0) == Approx(0.1));
  b.take(300, 0.1);  // a debt: the next slice waits for it
  CHECK(b.wait_for(50, 0.1) == Approx(0.25));
  CHECK(b.tokens(0.35) == Approx(50));
  b.drain(0.35);
  CHECK(b.tokens(0.35) == 0);
  CHECK(b.tokens(10.0) == Approx(100));  // never more than the burst
  b.set_tokens(20, 10.0);  // a new run's small allowance
  CHECK(b.tokens(10.0) == Approx(20));
  b.set_tokens(1e6, 10.0);
  CHECK(b.tokens(10.0) == Approx(100));
  TokenBucket unlimited;
  unlimited.set_rate(0, 1, 0.0);
  CHECK(unlimited.wait_for(1e9, 0.0) == 0);
  CHECK(pacing_slice_bytes(4.49e6 / 8) == Approx(5612.5));
  CHECK(pacing_slice_bytes(10) == 1024);
  CHECK(pacing_slice_bytes(1e9) == 65536);
  CHECK(pacing_slice_bytes(12500, 0.25) == Approx(3125));  // 100 kbit/s at a 250 ms quantum
}
