// Minimal Arduino API for running ihmkit_board.ino on a POSIX host (tests only).
// The "board" serves the master side of a pseudo-terminal; the host driver opens
// the slave path that main() prints on stdout.
#pragma once
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>

unsigned long millis();

class HostSerial {
 public:
  void begin(unsigned long baud);
  int available();
  int read();
  size_t write(const uint8_t *data, size_t len);
  size_t print(const char *text);
  size_t print(char c);
  explicit operator bool() const { return true; }
};

extern HostSerial Serial;
