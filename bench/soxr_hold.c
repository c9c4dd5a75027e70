/* How much input libsoxr holds back when it is fed one sample at a time (docs/serve.md,
 * "Latency"): for each quality recipe and phase response, the largest n / from - out(n) / to
 * over 10 s of silence, in seconds, where out(n) is the output after n input samples (libsoxr's
 * output count depends only on n, not on the chunks; audio::StreamResampler::delay_seconds()
 * measures the same for the HQ linear-phase recipe it uses).
 *   cc -O2 bench/soxr_hold.c -lsoxr -o /tmp/soxr_hold && /tmp/soxr_hold */
#include <soxr.h>
#include <stdio.h>

static double hold(double from, double to, unsigned long recipe) {
  soxr_error_t err = NULL;
  const soxr_io_spec_t io = soxr_io_spec(SOXR_FLOAT32_I, SOXR_FLOAT32_I);
  const soxr_quality_spec_t q = soxr_quality_spec(recipe, 0);
  soxr_t s = soxr_create(from, to, 1, &err, &io, &q, NULL);
  if (err) {
    fprintf(stderr, "soxr_create: %s\n", err);
    return -1;
  }
  static float out[1 << 16];
  const float zero = 0;
  long n = 0, got = 0;
  double most = 0;
  while (n < (long)(10 * from)) {
    size_t idone = 0, odone = 0;
    soxr_process(s, &zero, 1, &idone, out, sizeof out / sizeof *out, &odone);
    n += (long)idone;
    got += (long)odone;
    const double h = n / from - got / to;
    if (h > most) most = h;
  }
  soxr_delete(s);
  return most;
}

int main(void) {
  const struct {
    const char* name;
    unsigned long recipe;
  } r[] = {{"HQ linear", SOXR_HQ}, {"HQ intermediate", SOXR_HQ | SOXR_INTERMEDIATE_PHASE},
           {"HQ minimum", SOXR_HQ | SOXR_MINIMUM_PHASE}, {"MQ linear", SOXR_MQ},
           {"MQ intermediate", SOXR_MQ | SOXR_INTERMEDIATE_PHASE}, {"MQ minimum", SOXR_MQ | SOXR_MINIMUM_PHASE},
           {"LQ linear", SOXR_LQ}, {"LQ intermediate", SOXR_LQ | SOXR_INTERMEDIATE_PHASE},
           {"LQ minimum", SOXR_LQ | SOXR_MINIMUM_PHASE}, {"QQ (cubic)", SOXR_QQ}};
  const double from[] = {16000, 44100, 48000};
  printf("| recipe | 16 kHz -> 4 kHz | 44.1 kHz -> 4 kHz | 48 kHz -> 4 kHz |\n|---|---|---|---|\n");
  for (size_t i = 0; i < sizeof r / sizeof *r; ++i) {
    printf("| %s |", r[i].name);
    for (size_t f = 0; f < 3; ++f) printf(" %.3f s |", hold(from[f], 4000, r[i].recipe));
    printf("\n");
  }
  return 0;
}
