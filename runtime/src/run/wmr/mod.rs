//! `teleop run` of a WMR scenario (ch. 3, §5.1, Fig. 5.1-5.15): the plant
//! (the 2-DOF device with the operator's hand, the robot, its world, its
//! bumper and its sonars, hardware in the loop), the WMR master (1 kHz),
//! the WMR slave (500 Hz), the link relay and the recorder, as threads of
//! one process; then the simulator's checks on the rt books and trace,
//! the per-loop deadline table and the figures.

pub mod books;
pub mod recorder;
pub mod report;
pub mod roles;
pub mod run;
