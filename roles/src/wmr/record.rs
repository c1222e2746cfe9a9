//! The byte form of the WMR cores' inputs and outputs
//! ([`Record`](crate::record::Record)), and the cores as [`Core`]s.

use teleop_control::wmr::{MasterToSlave, PacketFlags, SlaveToMaster, WmrCommand, WmrMeasurement};

use super::{
    Incoming, StickReading, WmrCounts, WmrMasterCore, WmrMasterInputs, WmrMasterOutputs,
    WmrMasterState, WmrSlaveCore, WmrSlaveInputs, WmrSlaveOutputs, WmrSlaveState,
};
use crate::record::{Reader, Record, RecordError, Writer};
use crate::role::Core;
use crate::{Nanos, record_struct};

impl Record for PacketFlags {
    fn put(&self, w: &mut Writer<'_>) -> Result<(), RecordError> {
        self.0.put(w)
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, RecordError> {
        Ok(PacketFlags(u32::take(r)?))
    }
}

impl Record for WmrCommand {
    fn put(&self, w: &mut Writer<'_>) -> Result<(), RecordError> {
        let tag: u8 = match self {
            WmrCommand::Torque(_) => 0,
            WmrCommand::Velocity(_) => 1,
        };
        tag.put(w)?;
        self.value().put(w)
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, RecordError> {
        let at = r.position();
        let tag = u8::take(r)?;
        let v = nalgebra::Vector2::take(r)?;
        match tag {
            0 => Ok(WmrCommand::Torque(v)),
            1 => Ok(WmrCommand::Velocity(v)),
            tag => Err(RecordError::BadTag { at, tag }),
        }
    }
}

impl<P: Record> Record for Incoming<P> {
    fn put(&self, w: &mut Writer<'_>) -> Result<(), RecordError> {
        self.session.put(w)?;
        self.packet.put(w)
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, RecordError> {
        Ok(Incoming {
            session: u64::take(r)?,
            packet: P::take(r)?,
        })
    }
}

record_struct!(MasterToSlave {
    seq,
    q,
    energy,
    flags
});
record_struct!(SlaveToMaster {
    seq,
    signal,
    energy,
    flags
});
record_struct!(WmrMeasurement { nu, omega, phi });
record_struct!(StickReading {
    q,
    q_dot,
    reengage,
    released_at
});
record_struct!(WmrCounts {
    bad_readings,
    received,
    accepted,
    modulated,
    rejected,
    sent,
    releases
});
record_struct!(WmrMasterInputs { reading, packets });
record_struct!(WmrMasterState {
    q,
    q_dot,
    force,
    set_position,
    energy,
    spring_energy,
    pending_dissipation,
    energy_in,
    energy_out,
    deficit,
    modulated,
    saturations,
    link,
    counts,
});
record_struct!(WmrMasterOutputs {
    force,
    sends,
    echo,
    state
});
record_struct!(WmrSlaveInputs {
    measurement,
    ranges,
    packets
});
record_struct!(WmrSlaveState {
    measurement,
    delta,
    command,
    set_position,
    energy,
    heading_storage,
    pending_dissipation,
    deficit,
    modulated,
    stopped,
    sonar_stale,
    link,
    counts,
});
record_struct!(WmrSlaveOutputs {
    command,
    sends,
    echo,
    state
});

impl Core for WmrMasterCore {
    const ROLE: &'static str = "wmr_master";
    type Inputs = WmrMasterInputs;
    type Outputs = WmrMasterOutputs;
    fn tick(&mut self, now: Nanos, inputs: &WmrMasterInputs) -> WmrMasterOutputs {
        WmrMasterCore::tick(self, now, inputs)
    }
}

impl Core for WmrSlaveCore {
    const ROLE: &'static str = "wmr_slave";
    type Inputs = WmrSlaveInputs;
    type Outputs = WmrSlaveOutputs;
    fn tick(&mut self, now: Nanos, inputs: &WmrSlaveInputs) -> WmrSlaveOutputs {
        WmrSlaveCore::tick(self, now, inputs)
    }
}
