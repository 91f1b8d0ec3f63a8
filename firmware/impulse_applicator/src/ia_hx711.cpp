/**
 * @file ia_hx711.cpp
 * Bit-banged HX711 read (see ia_hx711.h).
 */
#include "ia_hx711.h"

namespace ia {

bool Hx711::pulse() {
  pins_.lock();
  pins_.sck(true);
  pins_.pause();
  bool bit = pins_.dout();
  pins_.sck(false);
  pins_.unlock();
  pins_.pause();
  return bit;
}

int32_t Hx711::read() {
  uint32_t v = 0;
  for (uint8_t i = 0; i < 24; ++i) v = (v << 1) | (pulse() ? 1u : 0u);
  pulse();  // 25th pulse: channel A, gain 128
  if (v & 0x800000UL) v |= 0xFF000000UL;
  return (int32_t)v;
}

}  // namespace ia
