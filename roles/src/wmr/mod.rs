//! The tele-driving roles of ch. 3 (§5.1): the WMR master (1 kHz, the
//! 2-DOF haptic device) and the WMR slave (500 Hz, the robot).
