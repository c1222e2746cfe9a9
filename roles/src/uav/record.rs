//! The byte form of the UAV cores' inputs and outputs
//! ([`Record`](crate::record::Record)), and the cores as [`Core`]s.

use teleop_control::uav::{CommandFlags, UavCommand};

use super::flight::{
    Desired, Flight, FlightEstimate, FlightInputs, FlightOutputs, MocapEnd, MocapFrame,
};
use super::master::{
    Feedback, HapticSample, Master, MasterBooks, MasterInputs, MasterOutputs, QPacket,
};
use super::virtual_environment::{
    UavEstimate, UpPacket, VeInputs, VeOutputs, VeState, VirtualEnvironment,
};
use crate::record::{Reader, Record, RecordError, Writer};
use crate::role::Core;
use crate::{Nanos, record_struct};

impl Record for MocapEnd {
    fn put(&self, w: &mut Writer<'_>) -> Result<(), RecordError> {
        let tag: u8 = match self {
            MocapEnd::Drained => 0,
            MocapEnd::Timeout => 1,
            MocapEnd::Refused => 2,
        };
        tag.put(w)
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, RecordError> {
        let at = r.position();
        Ok(match u8::take(r)? {
            0 => MocapEnd::Drained,
            1 => MocapEnd::Timeout,
            2 => MocapEnd::Refused,
            tag => return Err(RecordError::BadTag { at, tag }),
        })
    }
}

record_struct!(HapticSample {
    t,
    position,
    velocity,
    reengage,
    released_at,
    actuator_work
});
record_struct!(Feedback {
    session,
    seq,
    sample
});
record_struct!(MasterInputs {
    dt,
    reading,
    feedback
});
record_struct!(QPacket {
    q,
    origin_t,
    reengage
});
record_struct!(MasterBooks {
    q,
    tau,
    ybar,
    energy,
    spring_energy,
    pending_dissipation,
    deficit,
    accepted,
    modulated,
    rejected,
    bad_readings,
    reading_t,
    link_state,
});
record_struct!(MasterOutputs {
    tau,
    sends,
    send,
    books,
    echo
});
record_struct!(UpPacket {
    session,
    seq,
    origin_t,
    sample,
    reengage
});
record_struct!(UavEstimate {
    t,
    position,
    velocity,
    valid
});
record_struct!(VeInputs { estimate, packets });
record_struct!(VeState {
    desired,
    p,
    p_dot,
    gradient,
    feedback,
    link_state,
    landed,
    placed,
    up_received,
    up_accepted,
    up_rejected,
    bad_inputs,
    origin_t,
});
record_struct!(VeOutputs { sends, state, echo });
record_struct!(MocapFrame {
    t,
    position,
    attitude
});
record_struct!(Desired {
    t,
    trajectory,
    landed,
    placed,
    origin_t
});
record_struct!(FlightInputs {
    dt,
    frames,
    end,
    desired
});
impl Record for CommandFlags {
    fn put(&self, w: &mut Writer<'_>) -> Result<(), RecordError> {
        self.0.put(w)
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, RecordError> {
        u8::take(r).map(CommandFlags)
    }
}
record_struct!(UavCommand {
    thrust,
    body_rates,
    flags
});
record_struct!(FlightEstimate {
    position,
    velocity,
    valid,
    saturated,
    command,
    bad_inputs,
    origin_t
});
record_struct!(FlightOutputs { command, estimate });

impl Core for Master {
    const ROLE: &'static str = "haptic_master";
    type Inputs = MasterInputs;
    type Outputs = MasterOutputs;
    fn tick(&mut self, now: Nanos, inputs: &MasterInputs) -> MasterOutputs {
        Master::tick(self, now, inputs)
    }
}

impl Core for VirtualEnvironment {
    const ROLE: &'static str = "virtual_environment";
    type Inputs = VeInputs;
    type Outputs = VeOutputs;
    fn tick(&mut self, now: Nanos, inputs: &VeInputs) -> VeOutputs {
        VirtualEnvironment::tick(self, now, inputs)
    }
}

impl Core for Flight {
    const ROLE: &'static str = "flight";
    type Inputs = FlightInputs;
    type Outputs = FlightOutputs;
    fn tick(&mut self, now: Nanos, inputs: &FlightInputs) -> FlightOutputs {
        Flight::tick(self, now, inputs)
    }
}
