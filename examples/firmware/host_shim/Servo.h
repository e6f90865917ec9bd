// Servo.h stand-in for the host build: records the last command, drives nothing.
#pragma once
#include "Arduino.h"

class Servo {
 public:
  uint8_t attach(int pin) { pin_ = pin; return 1; }
  void write(int angle) { angle_ = angle; }
  void writeMicroseconds(int us) { us_ = us; }
  int read() const { return angle_; }

 private:
  int pin_ = -1;
  int angle_ = 90;
  int us_ = 1500;
};
