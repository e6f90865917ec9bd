// Runs setup() and loop() of the sketch against a pseudo-terminal (tests only).
//
//   g++ -std=c++17 -I host_shim -include Arduino.h -x c++ ihmkit_board/ihmkit_board.ino
//       -x none host_shim/host_main.cpp -o ihmkit_board_host
//
// Prints the pty slave path on stdout, then serves it until stdin closes.
#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "Arduino.h"

void setup();
void loop();

HostSerial Serial;
static int master_fd = -1;
static unsigned char rx_buf[4096];
static size_t rx_len = 0, rx_pos = 0;
static struct timespec t0;

unsigned long millis() {
  struct timespec now;
  clock_gettime(CLOCK_MONOTONIC, &now);
  return (unsigned long)((now.tv_sec - t0.tv_sec) * 1000L + (now.tv_nsec - t0.tv_nsec) / 1000000L);
}

void HostSerial::begin(unsigned long) {}

int HostSerial::available() {
  if (rx_pos == rx_len) {
    rx_pos = rx_len = 0;
    ssize_t n = ::read(master_fd, rx_buf, sizeof(rx_buf));
    if (n > 0) rx_len = (size_t)n;
  }
  return (int)(rx_len - rx_pos);
}

int HostSerial::read() { return available() > 0 ? rx_buf[rx_pos++] : -1; }

size_t HostSerial::write(const uint8_t *data, size_t len) {
  size_t done = 0;
  while (done < len) {
    ssize_t n = ::write(master_fd, data + done, len - done);
    if (n <= 0) break;
    done += (size_t)n;
  }
  return done;
}

size_t HostSerial::print(const char *text) { return write((const uint8_t *)text, strlen(text)); }

size_t HostSerial::print(char c) { return write((const uint8_t *)&c, 1); }

int main() {
  clock_gettime(CLOCK_MONOTONIC, &t0);
  master_fd = posix_openpt(O_RDWR | O_NOCTTY);
  if (master_fd < 0 || grantpt(master_fd) != 0 || unlockpt(master_fd) != 0) return 1;
  const char *slave_path = ptsname(master_fd);
  int slave_fd = open(slave_path, O_RDWR | O_NOCTTY);  // held open: the pty lives on
  struct termios tio;
  tcgetattr(slave_fd, &tio);
  cfmakeraw(&tio);
  tcsetattr(slave_fd, TCSANOW, &tio);
  fcntl(master_fd, F_SETFL, fcntl(master_fd, F_GETFL) | O_NONBLOCK);
  printf("%s\n", slave_path);
  fflush(stdout);
  setup();
  struct pollfd in = {STDIN_FILENO, POLLIN, 0};
  for (;;) {
    loop();
    if (poll(&in, 1, 0) > 0) {  // stdin closed or written: stop
      char c;
      if (::read(STDIN_FILENO, &c, 1) <= 0 || c == 'q') break;
    }
    usleep(200);
  }
  close(slave_fd);
  close(master_fd);
  return 0;
}
