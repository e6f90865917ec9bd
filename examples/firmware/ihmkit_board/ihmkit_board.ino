// ihmkit_board: friction-surface switch (and optional parallel gripper) firmware.
//
// Speaks the ihmkit board line protocol (ihmkit/hw/board/protocol.py, table in
// ../README.md) at 57600 baud, 8N1, on the USB serial port of an Arduino-class
// board (Uno, Nano, Leonardo, Mega...). Every line, both ways:
//
//     <seq> <WORD> [<arg> ...] *<CC>\n
//
// CC is the CRC-8/SMBUS (poly 0x07, init 0) of the bytes before " *", two
// upper-case hex digits. The board echoes the request's seq in its reply and uses
// seq 0 for the READY banner it prints after every reset.
//
// Hardware (see ../README.md for wiring):
//   * two hobby servos, one per finger, each turning that finger's friction
//     surface between its HIGH and LOW position (Servo.h);
//   * optionally a hobby servo (or a linear servo) driving a parallel gripper,
//     commanded in micrometres of finger separation with a speed limit.
//
// The loop never blocks: a surface change is confirmed (the "OK F ..." reply) only
// after SWITCH_MS, the servo's travel time, while other commands keep being served.

#include <Servo.h>

// ---------------------------------------------------------------- configuration
#define FIRMWARE_NAME "ihmkit_board"
#define FIRMWARE_VERSION "1.0.0"
#ifndef BOARD_SERIAL
#define BOARD_SERIAL "VF000001"  // give every board its own; no spaces, no '*'
#endif

#define BAUD 57600
#define MAX_LINE 64  // bytes including the '\n'; must match ihmkit.hw.board.protocol.MAX_LINE

#define PIN_SERVO_LEFT 9
#define PIN_SERVO_RIGHT 10
// Servo angles (deg) that put each surface in place; tune them on your hand.
#define LEFT_HIGH_DEG 30
#define LEFT_LOW_DEG 120
#define RIGHT_HIGH_DEG 150
#define RIGHT_LOW_DEG 60
#ifndef SWITCH_MS
#define SWITCH_MS 500  // time a surface servo needs to travel and settle
#endif

#ifndef GRIPPER_FITTED
#define GRIPPER_FITTED 0  // 1 when a gripper servo is on PIN_GRIPPER
#endif
#define PIN_GRIPPER 11
#define GRIPPER_MIN_UM 0L
#define GRIPPER_MAX_UM 80000L
#define GRIPPER_START_UM 50000L
#define GRIPPER_SPEED_UM_S 20000L  // speed limit of the separation
#define GRIPPER_US_AT_MIN 1000L    // servo pulse width at GRIPPER_MIN_UM
#define GRIPPER_US_AT_MAX 2000L    // servo pulse width at GRIPPER_MAX_UM

// ------------------------------------------------------------------ error codes
#define ERR_CHECKSUM 1
#define ERR_UNKNOWN 2
#define ERR_ARGS 3
#define ERR_RANGE 4
#define ERR_NO_GRIPPER 5
#define ERR_OVERFLOW 6

// ------------------------------------------------------------------------ state
enum { LEFT = 0, RIGHT = 1 };

Servo surfaceServo[2];
const int highDeg[2] = {LEFT_HIGH_DEG, RIGHT_HIGH_DEG};
const int lowDeg[2] = {LEFT_LOW_DEG, RIGHT_LOW_DEG};
char surface[2] = {'H', 'H'};        // set point of each surface
unsigned long moveDoneAt[2] = {0, 0};  // millis() when the servo has arrived
uint8_t pendingSeq[2] = {0, 0};        // seq of an unconfirmed F request, 0 = none

#if GRIPPER_FITTED
Servo gripperServo;
#endif
long gripperUm = GRIPPER_START_UM;     // present separation (model of the servo)
long gripperTargetUm = GRIPPER_START_UM;
unsigned long gripperLastMs = 0;
long gripperRemainder = 0;             // sub-micrometre motion carried between steps

char rxLine[MAX_LINE + 1];
uint8_t rxLen = 0;
bool rxOverflow = false;

// ------------------------------------------------------------------------ wire
uint8_t crc8(const char *data, size_t len) {
  uint8_t crc = 0;
  for (size_t i = 0; i < len; i++) {
    crc ^= (uint8_t)data[i];
    for (uint8_t b = 0; b < 8; b++) {
      crc = (crc & 0x80) ? (uint8_t)((crc << 1) ^ 0x07) : (uint8_t)(crc << 1);
    }
  }
  return crc;
}

// Send "<body> *CC\n". body must be shorter than MAX_LINE - 4.
void sendLine(const char *body) {
  char trailer[6];
  size_t len = strlen(body);
  snprintf(trailer, sizeof(trailer), " *%02X", crc8(body, len));
  Serial.write((const uint8_t *)body, len);
  Serial.print(trailer);
  Serial.print('\n');
}

void sendError(uint8_t seq, uint8_t code, const char *text) {
  char body[MAX_LINE];
  snprintf(body, sizeof(body), "%u ERR %u %s", seq, code, text);
  sendLine(body);
}

void sendOk(uint8_t seq, const char *args) {
  char body[MAX_LINE];
  if (args[0] == '\0') {
    snprintf(body, sizeof(body), "%u OK", seq);
  } else {
    snprintf(body, sizeof(body), "%u OK %s", seq, args);
  }
  sendLine(body);
}

void sendReady() {
  sendLine("0 READY " FIRMWARE_NAME " " FIRMWARE_VERSION " " BOARD_SERIAL);
}

bool isHexUpper(char c) { return (c >= '0' && c <= '9') || (c >= 'A' && c <= 'F'); }

uint8_t hexValue(char c) { return (c <= '9') ? (uint8_t)(c - '0') : (uint8_t)(c - 'A' + 10); }

// Parse a decimal token into *out; false unless it is all digits and <= maxValue.
bool parseUnsigned(const char *tok, unsigned long maxValue, unsigned long *out) {
  if (tok == NULL || *tok == '\0') return false;
  unsigned long value = 0;
  for (const char *p = tok; *p; p++) {
    if (*p < '0' || *p > '9') return false;
    value = value * 10 + (unsigned long)(*p - '0');
    if (value > maxValue) return false;
  }
  *out = value;
  return true;
}

// The seq of a line whose checksum failed, if its first token is a valid one.
uint8_t leadingSeq(const char *line) {
  unsigned long value = 0;
  const char *p = line;
  if (*p < '0' || *p > '9') return 0;
  while (*p >= '0' && *p <= '9') {
    value = value * 10 + (unsigned long)(*p - '0');
    if (value > 255) return 0;
    p++;
  }
  return (*p == ' ') ? (uint8_t)value : 0;
}

// ------------------------------------------------------------------ actuators
bool surfaceMoving(uint8_t finger) { return (long)(millis() - moveDoneAt[finger]) < 0; }

void driveSurface(uint8_t finger, char level) {
  surfaceServo[finger].write(level == 'H' ? highDeg[finger] : lowDeg[finger]);
}

void confirmSurface(uint8_t finger) {
  char args[8];
  snprintf(args, sizeof(args), "F %c %c", finger == LEFT ? 'L' : 'R', surface[finger]);
  sendOk(pendingSeq[finger], args);
  pendingSeq[finger] = 0;
}

void stepGripper() {
  unsigned long now = millis();
  unsigned long dt = now - gripperLastMs;
  gripperLastMs = now;
  if (gripperUm == gripperTargetUm) {
    gripperRemainder = 0;
    return;
  }
  gripperRemainder += (long)dt * GRIPPER_SPEED_UM_S;  // um * 1000
  long step = gripperRemainder / 1000L;
  gripperRemainder -= step * 1000L;
  long gap = gripperTargetUm - gripperUm;
  if (labs(gap) <= step) {
    gripperUm = gripperTargetUm;
  } else {
    gripperUm += (gap > 0) ? step : -step;
  }
#if GRIPPER_FITTED
  long us = GRIPPER_US_AT_MIN + (gripperUm - GRIPPER_MIN_UM) * (GRIPPER_US_AT_MAX - GRIPPER_US_AT_MIN) /
                                    (GRIPPER_MAX_UM - GRIPPER_MIN_UM);
  gripperServo.writeMicroseconds((int)us);
#endif
}

long gripperRateUmS() {
  if (gripperUm == gripperTargetUm) return 0;
  return (gripperTargetUm > gripperUm) ? GRIPPER_SPEED_UM_S : -GRIPPER_SPEED_UM_S;
}

// -------------------------------------------------------------------- commands
void handleLine(char *line) {
  size_t len = strlen(line);
  if (len > 0 && line[len - 1] == '\r') line[--len] = '\0';
  // Trailer " *CC": verify the checksum before trusting anything else.
  if (len < 4 || line[len - 4] != ' ' || line[len - 3] != '*' || !isHexUpper(line[len - 2]) ||
      !isHexUpper(line[len - 1])) {
    sendError(leadingSeq(line), ERR_ARGS, "ARGS");
    return;
  }
  uint8_t sent = (uint8_t)(hexValue(line[len - 2]) << 4 | hexValue(line[len - 1]));
  size_t bodyLen = len - 4;
  if (crc8(line, bodyLen) != sent) {
    sendError(leadingSeq(line), ERR_CHECKSUM, "CHECKSUM");
    return;
  }
  line[bodyLen] = '\0';

  // Split on single spaces; an empty token (two spaces in a row) is malformed.
  uint8_t headSeq = leadingSeq(line);
  char *tok[5];
  uint8_t n = 0;
  bool tooMany = false;
  char *p = line;
  for (;;) {
    char *space = strchr(p, ' ');
    if (space != NULL) *space = '\0';
    if (*p == '\0') {
      sendError(headSeq, ERR_ARGS, "ARGS");
      return;
    }
    if (n < 5) {
      tok[n++] = p;
    } else {
      tooMany = true;
    }
    if (space == NULL) break;
    p = space + 1;
  }
  unsigned long seqValue;
  if (n < 2 || !parseUnsigned(tok[0], 255, &seqValue) || seqValue == 0) {
    sendError(0, ERR_ARGS, "ARGS");
    return;
  }
  uint8_t seq = (uint8_t)seqValue;
  if (tooMany) {
    sendError(seq, ERR_ARGS, "ARGS");
    return;
  }
  const char *cmd = tok[1];
  uint8_t argc = n - 2;
  char args[MAX_LINE];

  if (strcmp(cmd, "PING") == 0 && argc == 0) {
    sendOk(seq, "");
  } else if (strcmp(cmd, "ID") == 0 && argc == 0) {
    sendOk(seq, FIRMWARE_NAME " " FIRMWARE_VERSION " " BOARD_SERIAL);
  } else if (strcmp(cmd, "F") == 0) {
    if (argc != 2 || strlen(tok[2]) != 1 || strlen(tok[3]) != 1 ||
        (tok[2][0] != 'L' && tok[2][0] != 'R') || (tok[3][0] != 'H' && tok[3][0] != 'L')) {
      sendError(seq, ERR_ARGS, "ARGS");
      return;
    }
    uint8_t finger = (tok[2][0] == 'L') ? LEFT : RIGHT;
    char level = tok[3][0];
    if (surface[finger] != level) {
      surface[finger] = level;
      driveSurface(finger, level);
      moveDoneAt[finger] = millis() + SWITCH_MS;
    }
    pendingSeq[finger] = seq;  // a resend replaces the older request's confirmation
    if (!surfaceMoving(finger)) confirmSurface(finger);
  } else if (strcmp(cmd, "FQ") == 0 && argc == 0) {
    snprintf(args, sizeof(args), "%s%c %s%c", surfaceMoving(LEFT) ? "M" : "", surface[LEFT],
             surfaceMoving(RIGHT) ? "M" : "", surface[RIGHT]);
    sendOk(seq, args);
  } else if (strcmp(cmd, "G") == 0 || strcmp(cmd, "GQ") == 0 || strcmp(cmd, "S") == 0) {
    if (!GRIPPER_FITTED) {
      sendError(seq, ERR_NO_GRIPPER, "NO_GRIPPER");
    } else if (strcmp(cmd, "G") == 0) {
      unsigned long um;
      if (argc != 1 || !parseUnsigned(tok[2], 10000000UL, &um)) {
        sendError(seq, ERR_ARGS, "ARGS");
      } else if ((long)um < GRIPPER_MIN_UM || (long)um > GRIPPER_MAX_UM) {
        sendError(seq, ERR_RANGE, "RANGE");
      } else {
        stepGripper();
        gripperTargetUm = (long)um;
        snprintf(args, sizeof(args), "G %ld", gripperTargetUm);
        sendOk(seq, args);
      }
    } else if (argc != 0) {
      sendError(seq, ERR_ARGS, "ARGS");
    } else if (strcmp(cmd, "GQ") == 0) {
      stepGripper();
      snprintf(args, sizeof(args), "%ld %ld", gripperUm, gripperRateUmS());
      sendOk(seq, args);
    } else {  // S
      stepGripper();
      gripperTargetUm = gripperUm;
      sendOk(seq, "");
    }
  } else if (strcmp(cmd, "PING") == 0 || strcmp(cmd, "ID") == 0 || strcmp(cmd, "FQ") == 0) {
    sendError(seq, ERR_ARGS, "ARGS");
  } else {
    sendError(seq, ERR_UNKNOWN, "UNKNOWN");
  }
}

// ----------------------------------------------------------------- arduino
void setup() {
  Serial.begin(BAUD);
  surfaceServo[LEFT].attach(PIN_SERVO_LEFT);
  surfaceServo[RIGHT].attach(PIN_SERVO_RIGHT);
  for (uint8_t f = 0; f < 2; f++) {
    driveSurface(f, 'H');  // power up holding: both surfaces high
    moveDoneAt[f] = millis() + SWITCH_MS;
  }
#if GRIPPER_FITTED
  gripperServo.attach(PIN_GRIPPER);
#endif
  gripperLastMs = millis();
  stepGripper();
#if defined(USBCON)
  // Native-USB boards (Leonardo, Micro): they send nothing until the host asserts
  // DTR (open with SerialBoard.open(..., dtr=True)); wait a moment for it.
  unsigned long start = millis();
  while (!Serial && millis() - start < 2000) {
  }
#endif
  sendReady();
}

void loop() {
  while (Serial.available() > 0) {
    char c = (char)Serial.read();
    if (c == '\n') {
      if (rxOverflow) {
        sendError(0, ERR_OVERFLOW, "OVERFLOW");
      } else {
        rxLine[rxLen] = '\0';
        handleLine(rxLine);
      }
      rxLen = 0;
      rxOverflow = false;
    } else if (rxLen < MAX_LINE - 1) {
      rxLine[rxLen++] = c;
    } else {
      rxOverflow = true;
    }
  }
  for (uint8_t f = 0; f < 2; f++) {
    if (pendingSeq[f] != 0 && !surfaceMoving(f)) confirmSurface(f);
  }
  stepGripper();
}
