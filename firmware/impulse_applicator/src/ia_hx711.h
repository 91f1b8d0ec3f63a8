/**
 * @file ia_hx711.h
 * Minimal HX711 (24-bit load-cell ADC) reader, portable over a pin interface.
 *
 * The HX711 pulls DOUT low when a conversion is ready; 24 clock pulses shift the
 * two's-complement result out MSB first, and a 25th pulse selects channel A,
 * gain 128 for the next conversion. SCK high for more than 60 us powers the
 * chip down, so each high phase runs with interrupts masked.
 */
#ifndef IA_HX711_H
#define IA_HX711_H

#include <stdint.h>

namespace ia {

class Hx711Pins {
 public:
  virtual bool dout() = 0;
  virtual void sck(bool high) = 0;
  /** About 1 us pause between clock edges. */
  virtual void pause() = 0;
  virtual void lock() = 0;
  virtual void unlock() = 0;
};

class Hx711 {
 public:
  explicit Hx711(Hx711Pins& pins) : pins_(pins) {}
  /** True when a conversion can be read without waiting. */
  bool ready() { return !pins_.dout(); }
  /** Read one conversion (call only when ready()); sign-extended to 32 bits. */
  int32_t read();

 private:
  bool pulse();
  Hx711Pins& pins_;
};

}  // namespace ia

#endif
