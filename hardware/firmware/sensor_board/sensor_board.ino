// climbcap sensor board: two antenna FSRs and one MPR121 (12 foot electrodes) to the host.
//
// Reference firmware for an Arduino-compatible board (tested target: any AVR/SAMD/RP2040
// Arduino with a hardware or USB-CDC serial port; e.g. Arduino Nano, Nano 33 IoT, Pico).
// Wiring: FSR dividers on A0 and A1 (10-bit analogRead, 0..1023); MPR121 breakout on I2C
// (SDA/SCL, address 0x5A) with electrode k wired to foot k of the robot configuration's
// [board] electrodes list. Library: Adafruit_MPR121 (Library Manager).
//
// Frame format, version 1 (docs/hardware.md; host side hardware/board_frame.py):
//   COBS( payload | CRC16 ) 0x00, all integers little-endian
//   payload: u8 version=1 | u16 seq | u32 board time us | u16 fsr0 | u16 fsr1 | u8 n |
//            n x u16 electrode filtered data
//   CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF) over the payload, low byte first.
// 12 electrodes: 38 payload+CRC bytes, 40 on the wire; at 200 frames/s that is 8 kB/s,
// 70 % of a 115200-baud UART (use USB-CDC or 230400 for more electrodes or rate).

#include <Wire.h>
#include <Adafruit_MPR121.h>

static const uint32_t BAUD = 115200;
static const uint32_t PERIOD_US = 5000;        // 200 frames per second
static const uint8_t N_ELECTRODES = 12;
static const uint8_t VERSION = 1;

Adafruit_MPR121 cap;
uint16_t seq = 0;
uint32_t next_us = 0;
bool have_mpr121 = false;

static uint16_t crc_ccitt(const uint8_t *p, size_t n) {
  uint16_t crc = 0xFFFF;
  while (n--) {
    crc ^= (uint16_t)(*p++) << 8;
    for (uint8_t b = 0; b < 8; b++) crc = (crc & 0x8000) ? (crc << 1) ^ 0x1021 : (crc << 1);
  }
  return crc;
}

// COBS-encode n bytes of src into dst (room for n + n/254 + 1); returns the length.
static size_t cobs_encode(const uint8_t *src, size_t n, uint8_t *dst) {
  size_t code_at = 0, out = 1;
  uint8_t code = 1;
  for (size_t i = 0; i < n; i++) {
    if (src[i] == 0) {
      dst[code_at] = code; code_at = out++; code = 1;
    } else {
      dst[out++] = src[i]; code++;
      if (code == 0xFF) { dst[code_at] = code; code_at = out++; code = 1; }
    }
  }
  dst[code_at] = code;
  return out;
}

static void put16(uint8_t *p, uint16_t v) { p[0] = v & 0xFF; p[1] = v >> 8; }
static void put32(uint8_t *p, uint32_t v) { for (uint8_t i = 0; i < 4; i++) p[i] = (v >> (8 * i)) & 0xFF; }

void setup() {
  Serial.begin(BAUD);
#if !defined(__AVR__)
  analogReadResolution(10);          // AVR is always 10 bit
#endif
  // without an MPR121 the frames carry n = 0 electrodes: the host sees every foot missing
  have_mpr121 = cap.begin(0x5A);
  next_us = micros();
}

void loop() {
  if ((int32_t)(micros() - next_us) < 0) return;
  next_us += PERIOD_US;
  uint8_t frame[12 + 2 * N_ELECTRODES + 2];
  uint8_t n = have_mpr121 ? N_ELECTRODES : 0;
  frame[0] = VERSION;
  put16(frame + 1, seq++);
  put32(frame + 3, micros());
  put16(frame + 7, analogRead(A0));
  put16(frame + 9, analogRead(A1));
  frame[11] = n;
  for (uint8_t i = 0; i < n; i++) put16(frame + 12 + 2 * i, cap.filteredData(i) & 0x3FF);
  size_t len = 12 + 2 * n;
  uint16_t crc = crc_ccitt(frame, len);
  put16(frame + len, crc);
  len += 2;
  uint8_t wire[sizeof(frame) + sizeof(frame) / 254 + 2];
  size_t m = cobs_encode(frame, len, wire);
  wire[m++] = 0x00;                  // delimiter
  Serial.write(wire, m);
}
