<?xml version="1.0" encoding="UTF-8"?>
<xtce:SpaceSystem xmlns:xtce="http://www.omg.org/spec/XTCE/20180204" name="RLV_HIL" shortDescription="RLV GNC hardware-in-the-loop link (generated from flight_sw/hil/packets.py; do not edit)">
  <xtce:TelemetryMetaData>
    <xtce:ParameterTypeSet>
      <xtce:FloatParameterType name="float64_t" sizeInBits="64">
        <xtce:UnitSet />
        <xtce:FloatDataEncoding sizeInBits="64" encoding="IEEE754_1985" />
      </xtce:FloatParameterType>
      <xtce:IntegerParameterType name="uint8_t" signed="false" sizeInBits="8">
        <xtce:UnitSet />
        <xtce:IntegerDataEncoding sizeInBits="8" encoding="unsigned" />
      </xtce:IntegerParameterType>
      <xtce:IntegerParameterType name="uint16_t" signed="false" sizeInBits="16">
        <xtce:UnitSet />
        <xtce:IntegerDataEncoding sizeInBits="16" encoding="unsigned" />
      </xtce:IntegerParameterType>
      <xtce:IntegerParameterType name="uint32_t" signed="false" sizeInBits="32">
        <xtce:UnitSet />
        <xtce:IntegerDataEncoding sizeInBits="32" encoding="unsigned" />
      </xtce:IntegerParameterType>
      <xtce:IntegerParameterType name="uint1_t" signed="false" sizeInBits="1">
        <xtce:UnitSet />
        <xtce:IntegerDataEncoding sizeInBits="1" encoding="unsigned" />
      </xtce:IntegerParameterType>
      <xtce:IntegerParameterType name="uint2_t" signed="false" sizeInBits="2">
        <xtce:UnitSet />
        <xtce:IntegerDataEncoding sizeInBits="2" encoding="unsigned" />
      </xtce:IntegerParameterType>
      <xtce:IntegerParameterType name="uint3_t" signed="false" sizeInBits="3">
        <xtce:UnitSet />
        <xtce:IntegerDataEncoding sizeInBits="3" encoding="unsigned" />
      </xtce:IntegerParameterType>
      <xtce:IntegerParameterType name="uint11_t" signed="false" sizeInBits="11">
        <xtce:UnitSet />
        <xtce:IntegerDataEncoding sizeInBits="11" encoding="unsigned" />
      </xtce:IntegerParameterType>
      <xtce:IntegerParameterType name="uint14_t" signed="false" sizeInBits="14">
        <xtce:UnitSet />
        <xtce:IntegerDataEncoding sizeInBits="14" encoding="unsigned" />
      </xtce:IntegerParameterType>
      <xtce:EnumeratedParameterType name="Mode_t">
        <xtce:UnitSet />
        <xtce:IntegerDataEncoding sizeInBits="8" encoding="unsigned" />
        <xtce:EnumerationList>
          <xtce:Enumeration value="0" label="ENTRY" />
          <xtce:Enumeration value="1" label="POWERED_DESCENT" />
          <xtce:Enumeration value="2" label="TERMINAL" />
          <xtce:Enumeration value="3" label="TOUCHDOWN" />
          <xtce:Enumeration value="4" label="SAFE" />
        </xtce:EnumerationList>
      </xtce:EnumeratedParameterType>
      <xtce:EnumeratedParameterType name="CommandCode_t">
        <xtce:UnitSet />
        <xtce:IntegerDataEncoding sizeInBits="8" encoding="unsigned" />
        <xtce:EnumerationList>
          <xtce:Enumeration value="1" label="ARM" />
          <xtce:Enumeration value="2" label="ABORT" />
          <xtce:Enumeration value="3" label="SET_SCENARIO" />
          <xtce:Enumeration value="4" label="PING" />
        </xtce:EnumerationList>
      </xtce:EnumeratedParameterType>
      <xtce:EnumeratedParameterType name="AckStatus_t">
        <xtce:UnitSet />
        <xtce:IntegerDataEncoding sizeInBits="8" encoding="unsigned" />
        <xtce:EnumerationList>
          <xtce:Enumeration value="0" label="ACCEPTED" />
          <xtce:Enumeration value="1" label="REJECTED" />
          <xtce:Enumeration value="2" label="INVALID" />
        </xtce:EnumerationList>
      </xtce:EnumeratedParameterType>
    </xtce:ParameterTypeSet>
    <xtce:ParameterSet>
      <xtce:Parameter name="ccsds_version" parameterTypeRef="uint3_t" />
      <xtce:Parameter name="ccsds_type" parameterTypeRef="uint1_t" />
      <xtce:Parameter name="ccsds_sec_hdr_flag" parameterTypeRef="uint1_t" />
      <xtce:Parameter name="ccsds_apid" parameterTypeRef="uint11_t" />
      <xtce:Parameter name="ccsds_seq_flags" parameterTypeRef="uint2_t" />
      <xtce:Parameter name="ccsds_seq_count" parameterTypeRef="uint14_t" />
      <xtce:Parameter name="ccsds_length" parameterTypeRef="uint16_t" />
      <xtce:Parameter name="time_tag_s" parameterTypeRef="float64_t" />
    </xtce:ParameterSet>
    <xtce:ContainerSet>
      <xtce:SequenceContainer name="CCSDSPacket" abstract="true" shortDescription="CCSDS 133.0-B-2 primary header + float64 time tag (secondary header)">
        <xtce:EntryList>
          <xtce:ParameterRefEntry parameterRef="ccsds_version" />
          <xtce:ParameterRefEntry parameterRef="ccsds_type" />
          <xtce:ParameterRefEntry parameterRef="ccsds_sec_hdr_flag" />
          <xtce:ParameterRefEntry parameterRef="ccsds_apid" />
          <xtce:ParameterRefEntry parameterRef="ccsds_seq_flags" />
          <xtce:ParameterRefEntry parameterRef="ccsds_seq_count" />
          <xtce:ParameterRefEntry parameterRef="ccsds_length" />
          <xtce:ParameterRefEntry parameterRef="time_tag_s" />
        </xtce:EntryList>
      </xtce:SequenceContainer>
    </xtce:ContainerSet>
  </xtce:TelemetryMetaData>
  <xtce:CommandMetaData>
    <xtce:ArgumentTypeSet>
      <xtce:FloatArgumentType name="float64_t" sizeInBits="64">
        <xtce:UnitSet />
        <xtce:FloatDataEncoding sizeInBits="64" encoding="IEEE754_1985" />
      </xtce:FloatArgumentType>
      <xtce:IntegerArgumentType name="uint8_t" signed="false" sizeInBits="8">
        <xtce:UnitSet />
        <xtce:IntegerDataEncoding sizeInBits="8" encoding="unsigned" />
      </xtce:IntegerArgumentType>
      <xtce:IntegerArgumentType name="uint16_t" signed="false" sizeInBits="16">
        <xtce:UnitSet />
        <xtce:IntegerDataEncoding sizeInBits="16" encoding="unsigned" />
      </xtce:IntegerArgumentType>
      <xtce:IntegerArgumentType name="uint32_t" signed="false" sizeInBits="32">
        <xtce:UnitSet />
        <xtce:IntegerDataEncoding sizeInBits="32" encoding="unsigned" />
      </xtce:IntegerArgumentType>
      <xtce:IntegerArgumentType name="uint1_t" signed="false" sizeInBits="1">
        <xtce:UnitSet />
        <xtce:IntegerDataEncoding sizeInBits="1" encoding="unsigned" />
      </xtce:IntegerArgumentType>
      <xtce:IntegerArgumentType name="uint2_t" signed="false" sizeInBits="2">
        <xtce:UnitSet />
        <xtce:IntegerDataEncoding sizeInBits="2" encoding="unsigned" />
      </xtce:IntegerArgumentType>
      <xtce:IntegerArgumentType name="uint3_t" signed="false" sizeInBits="3">
        <xtce:UnitSet />
        <xtce:IntegerDataEncoding sizeInBits="3" encoding="unsigned" />
      </xtce:IntegerArgumentType>
      <xtce:IntegerArgumentType name="uint11_t" signed="false" sizeInBits="11">
        <xtce:UnitSet />
        <xtce:IntegerDataEncoding sizeInBits="11" encoding="unsigned" />
      </xtce:IntegerArgumentType>
      <xtce:IntegerArgumentType name="uint14_t" signed="false" sizeInBits="14">
        <xtce:UnitSet />
        <xtce:IntegerDataEncoding sizeInBits="14" encoding="unsigned" />
      </xtce:IntegerArgumentType>
      <xtce:EnumeratedArgumentType name="Mode_t">
        <xtce:UnitSet />
        <xtce:IntegerDataEncoding sizeInBits="8" encoding="unsigned" />
        <xtce:EnumerationList>
          <xtce:Enumeration value="0" label="ENTRY" />
          <xtce:Enumeration value="1" label="POWERED_DESCENT" />
          <xtce:Enumeration value="2" label="TERMINAL" />
          <xtce:Enumeration value="3" label="TOUCHDOWN" />
          <xtce:Enumeration value="4" label="SAFE" />
        </xtce:EnumerationList>
      </xtce:EnumeratedArgumentType>
      <xtce:EnumeratedArgumentType name="CommandCode_t">
        <xtce:UnitSet />
        <xtce:IntegerDataEncoding sizeInBits="8" encoding="unsigned" />
        <xtce:EnumerationList>
          <xtce:Enumeration value="1" label="ARM" />
          <xtce:Enumeration value="2" label="ABORT" />
          <xtce:Enumeration value="3" label="SET_SCENARIO" />
          <xtce:Enumeration value="4" label="PING" />
        </xtce:EnumerationList>
      </xtce:EnumeratedArgumentType>
      <xtce:EnumeratedArgumentType name="AckStatus_t">
        <xtce:UnitSet />
        <xtce:IntegerDataEncoding sizeInBits="8" encoding="unsigned" />
        <xtce:EnumerationList>
          <xtce:Enumeration value="0" label="ACCEPTED" />
          <xtce:Enumeration value="1" label="REJECTED" />
          <xtce:Enumeration value="2" label="INVALID" />
        </xtce:EnumerationList>
      </xtce:EnumeratedArgumentType>
    </xtce:ArgumentTypeSet>
    <xtce:MetaCommandSet>
      <xtce:MetaCommand name="CCSDSCommand" abstract="true" shortDescription="CCSDS 133.0-B-2 primary header + float64 time tag (secondary header)">
        <xtce:ArgumentList>
          <xtce:Argument name="ccsds_version" argumentTypeRef="uint3_t" />
          <xtce:Argument name="ccsds_type" argumentTypeRef="uint1_t" />
          <xtce:Argument name="ccsds_sec_hdr_flag" argumentTypeRef="uint1_t" />
          <xtce:Argument name="ccsds_apid" argumentTypeRef="uint11_t" />
          <xtce:Argument name="ccsds_seq_flags" argumentTypeRef="uint2_t" />
          <xtce:Argument name="ccsds_seq_count" argumentTypeRef="uint14_t" />
          <xtce:Argument name="ccsds_length" argumentTypeRef="uint16_t" />
          <xtce:Argument name="time_tag_s" argumentTypeRef="float64_t" />
        </xtce:ArgumentList>
        <xtce:CommandContainer name="CCSDSCommand_container">
          <xtce:EntryList>
            <xtce:ArgumentRefEntry argumentRef="ccsds_version" />
            <xtce:ArgumentRefEntry argumentRef="ccsds_type" />
            <xtce:ArgumentRefEntry argumentRef="ccsds_sec_hdr_flag" />
            <xtce:ArgumentRefEntry argumentRef="ccsds_apid" />
            <xtce:ArgumentRefEntry argumentRef="ccsds_seq_flags" />
            <xtce:ArgumentRefEntry argumentRef="ccsds_seq_count" />
            <xtce:ArgumentRefEntry argumentRef="ccsds_length" />
            <xtce:ArgumentRefEntry argumentRef="time_tag_s" />
          </xtce:EntryList>
        </xtce:CommandContainer>
      </xtce:MetaCommand>
    </xtce:MetaCommandSet>
  </xtce:CommandMetaData>
  <xtce:SpaceSystem name="SENSOR" shortDescription="APID 0x100, 144 bytes">
    <xtce:TelemetryMetaData>
      <xtce:ParameterSet>
        <xtce:Parameter name="t_s" parameterTypeRef="/RLV_HIL/float64_t" shortDescription="sample time (simulated) [s]" />
        <xtce:Parameter name="m_kg" parameterTypeRef="/RLV_HIL/float64_t" shortDescription="vehicle mass [kg]" />
        <xtce:Parameter name="r_I_m_1" parameterTypeRef="/RLV_HIL/float64_t" shortDescription="CG position (x up, landing-site origin) [m, I]" />
        <xtce:Parameter name="r_I_m_2" parameterTypeRef="/RLV_HIL/float64_t" shortDescription="CG position (x up, landing-site origin) [m, I]" />
        <xtce:Parameter name="r_I_m_3" parameterTypeRef="/RLV_HIL/float64_t" shortDescription="CG position (x up, landing-site origin) [m, I]" />
        <xtce:Parameter name="v_I_m_s_1" parameterTypeRef="/RLV_HIL/float64_t" shortDescription="CG velocity [m/s, I]" />
        <xtce:Parameter name="v_I_m_s_2" parameterTypeRef="/RLV_HIL/float64_t" shortDescription="CG velocity [m/s, I]" />
        <xtce:Parameter name="v_I_m_s_3" parameterTypeRef="/RLV_HIL/float64_t" shortDescription="CG velocity [m/s, I]" />
        <xtce:Parameter name="q_BI_1" parameterTypeRef="/RLV_HIL/float64_t" shortDescription="attitude quaternion q1..q4 (q4 scalar), unit norm [scalar-last, B-&gt;I]" />
        <xtce:Parameter name="q_BI_2" parameterTypeRef="/RLV_HIL/float64_t" shortDescription="attitude quaternion q1..q4 (q4 scalar), unit norm [scalar-last, B-&gt;I]" />
        <xtce:Parameter name="q_BI_3" parameterTypeRef="/RLV_HIL/float64_t" shortDescription="attitude quaternion q1..q4 (q4 scalar), unit norm [scalar-last, B-&gt;I]" />
        <xtce:Parameter name="q_BI_4" parameterTypeRef="/RLV_HIL/float64_t" shortDescription="attitude quaternion q1..q4 (q4 scalar), unit norm [scalar-last, B-&gt;I]" />
        <xtce:Parameter name="omega_B_rad_s_1" parameterTypeRef="/RLV_HIL/float64_t" shortDescription="angular velocity of B w.r.t. I [rad/s, B]" />
        <xtce:Parameter name="omega_B_rad_s_2" parameterTypeRef="/RLV_HIL/float64_t" shortDescription="angular velocity of B w.r.t. I [rad/s, B]" />
        <xtce:Parameter name="omega_B_rad_s_3" parameterTypeRef="/RLV_HIL/float64_t" shortDescription="angular velocity of B w.r.t. I [rad/s, B]" />
        <xtce:Parameter name="valid" parameterTypeRef="/RLV_HIL/float64_t" shortDescription="1.0 = fresh sample, 0.0 = stale (repeats last) [1.0 / 0.0]" />
        <xtce:Parameter name="crc" parameterTypeRef="/RLV_HIL/uint16_t" shortDescription="CRC-16/CCITT-FALSE over all preceding bytes" />
      </xtce:ParameterSet>
      <xtce:ContainerSet>
        <xtce:SequenceContainer name="SENSOR" shortDescription="plant -&gt; FSW: gnc.interfaces.SensorData, flat LAYOUT order; one per control tick">
          <xtce:EntryList>
            <xtce:ParameterRefEntry parameterRef="t_s" />
            <xtce:ParameterRefEntry parameterRef="m_kg" />
            <xtce:ParameterRefEntry parameterRef="r_I_m_1" />
            <xtce:ParameterRefEntry parameterRef="r_I_m_2" />
            <xtce:ParameterRefEntry parameterRef="r_I_m_3" />
            <xtce:ParameterRefEntry parameterRef="v_I_m_s_1" />
            <xtce:ParameterRefEntry parameterRef="v_I_m_s_2" />
            <xtce:ParameterRefEntry parameterRef="v_I_m_s_3" />
            <xtce:ParameterRefEntry parameterRef="q_BI_1" />
            <xtce:ParameterRefEntry parameterRef="q_BI_2" />
            <xtce:ParameterRefEntry parameterRef="q_BI_3" />
            <xtce:ParameterRefEntry parameterRef="q_BI_4" />
            <xtce:ParameterRefEntry parameterRef="omega_B_rad_s_1" />
            <xtce:ParameterRefEntry parameterRef="omega_B_rad_s_2" />
            <xtce:ParameterRefEntry parameterRef="omega_B_rad_s_3" />
            <xtce:ParameterRefEntry parameterRef="valid" />
            <xtce:ParameterRefEntry parameterRef="crc" />
          </xtce:EntryList>
          <xtce:BaseContainer containerRef="/RLV_HIL/CCSDSPacket">
            <xtce:RestrictionCriteria>
              <xtce:ComparisonList>
                <xtce:Comparison parameterRef="/RLV_HIL/ccsds_apid" value="256" />
                <xtce:Comparison parameterRef="/RLV_HIL/ccsds_type" value="0" />
              </xtce:ComparisonList>
            </xtce:RestrictionCriteria>
          </xtce:BaseContainer>
        </xtce:SequenceContainer>
      </xtce:ContainerSet>
    </xtce:TelemetryMetaData>
  </xtce:SpaceSystem>
  <xtce:SpaceSystem name="ACTUATOR" shortDescription="APID 0x101, 80 bytes">
    <xtce:CommandMetaData>
      <xtce:MetaCommandSet>
        <xtce:MetaCommand name="ACTUATOR" shortDescription="FSW -&gt; plant: gnc.interfaces.ActuatorCommand, flat LAYOUT order; one per control tick">
          <xtce:BaseMetaCommand metaCommandRef="/RLV_HIL/CCSDSCommand">
            <xtce:ArgumentAssignmentList>
              <xtce:ArgumentAssignment argumentName="ccsds_version" argumentValue="0" />
              <xtce:ArgumentAssignment argumentName="ccsds_type" argumentValue="1" />
              <xtce:ArgumentAssignment argumentName="ccsds_sec_hdr_flag" argumentValue="1" />
              <xtce:ArgumentAssignment argumentName="ccsds_apid" argumentValue="257" />
              <xtce:ArgumentAssignment argumentName="ccsds_seq_flags" argumentValue="3" />
              <xtce:ArgumentAssignment argumentName="ccsds_length" argumentValue="73" />
            </xtce:ArgumentAssignmentList>
          </xtce:BaseMetaCommand>
          <xtce:ArgumentList>
            <xtce:Argument name="t_s" argumentTypeRef="/RLV_HIL/float64_t" shortDescription="time the command was issued (= the sensor t_s it answers) [s]" />
            <xtce:Argument name="thrust_n" argumentTypeRef="/RLV_HIL/float64_t" shortDescription="vacuum thrust demand, 0 = off [N vacuum]" />
            <xtce:Argument name="gimbal_y_rad" argumentTypeRef="/RLV_HIL/float64_t" shortDescription="TVC gimbal, +: +pitch moment about +y_B [rad]" />
            <xtce:Argument name="gimbal_z_rad" argumentTypeRef="/RLV_HIL/float64_t" shortDescription="TVC gimbal, +: +yaw moment about +z_B [rad]" />
            <xtce:Argument name="fin_rad_1" argumentTypeRef="/RLV_HIL/float64_t" shortDescription="fin deflections, fins 1..4 [rad]" />
            <xtce:Argument name="fin_rad_2" argumentTypeRef="/RLV_HIL/float64_t" shortDescription="fin deflections, fins 1..4 [rad]" />
            <xtce:Argument name="fin_rad_3" argumentTypeRef="/RLV_HIL/float64_t" shortDescription="fin deflections, fins 1..4 [rad]" />
            <xtce:Argument name="fin_rad_4" argumentTypeRef="/RLV_HIL/float64_t" shortDescription="fin deflections, fins 1..4 [rad]" />
            <xtce:Argument name="crc" argumentTypeRef="/RLV_HIL/uint16_t" shortDescription="CRC-16/CCITT-FALSE over all preceding bytes (computed by the sender)" />
          </xtce:ArgumentList>
          <xtce:CommandContainer name="ACTUATOR_container">
            <xtce:EntryList>
              <xtce:ArgumentRefEntry argumentRef="t_s" />
              <xtce:ArgumentRefEntry argumentRef="thrust_n" />
              <xtce:ArgumentRefEntry argumentRef="gimbal_y_rad" />
              <xtce:ArgumentRefEntry argumentRef="gimbal_z_rad" />
              <xtce:ArgumentRefEntry argumentRef="fin_rad_1" />
              <xtce:ArgumentRefEntry argumentRef="fin_rad_2" />
              <xtce:ArgumentRefEntry argumentRef="fin_rad_3" />
              <xtce:ArgumentRefEntry argumentRef="fin_rad_4" />
              <xtce:ArgumentRefEntry argumentRef="crc" />
            </xtce:EntryList>
            <xtce:BaseContainer containerRef="/RLV_HIL/CCSDSCommand_container" />
          </xtce:CommandContainer>
        </xtce:MetaCommand>
      </xtce:MetaCommandSet>
    </xtce:CommandMetaData>
  </xtce:SpaceSystem>
  <xtce:SpaceSystem name="TELEMETRY" shortDescription="APID 0x200, 228 bytes">
    <xtce:TelemetryMetaData>
      <xtce:ParameterSet>
        <xtce:Parameter name="t_s" parameterTypeRef="/RLV_HIL/float64_t" shortDescription="flight-software time of the record [s]" />
        <xtce:Parameter name="mode" parameterTypeRef="/RLV_HIL/Mode_t" shortDescription="mode id (flight software mode table)" />
        <xtce:Parameter name="flags" parameterTypeRef="/RLV_HIL/uint8_t" shortDescription="TelemetryFlag bits" />
        <xtce:Parameter name="scenario_id" parameterTypeRef="/RLV_HIL/uint8_t" shortDescription="selected scenario id" />
        <xtce:Parameter name="guidance_status" parameterTypeRef="/RLV_HIL/uint8_t" shortDescription="status id of the last guidance solve" />
        <xtce:Parameter name="plans_accepted" parameterTypeRef="/RLV_HIL/uint32_t" shortDescription="plans accepted into the plan store" />
        <xtce:Parameter name="cycle_slips" parameterTypeRef="/RLV_HIL/uint32_t" shortDescription="control cycles that missed their deadline" />
        <xtce:Parameter name="sensor_accepted" parameterTypeRef="/RLV_HIL/uint32_t" shortDescription="sensor packets accepted" />
        <xtce:Parameter name="sensor_rejected" parameterTypeRef="/RLV_HIL/uint32_t" shortDescription="sensor datagrams rejected (all reasons)" />
        <xtce:Parameter name="m_kg" parameterTypeRef="/RLV_HIL/float64_t" shortDescription="last sensor mass [kg]" />
        <xtce:Parameter name="r_I_m_1" parameterTypeRef="/RLV_HIL/float64_t" shortDescription="last sensor position [m, I]" />
        <xtce:Parameter name="r_I_m_2" parameterTypeRef="/RLV_HIL/float64_t" shortDescription="last sensor position [m, I]" />
        <xtce:Parameter name="r_I_m_3" parameterTypeRef="/RLV_HIL/float64_t" shortDescription="last sensor position [m, I]" />
        <xtce:Parameter name="v_I_m_s_1" parameterTypeRef="/RLV_HIL/float64_t" shortDescription="last sensor velocity [m/s, I]" />
        <xtce:Parameter name="v_I_m_s_2" parameterTypeRef="/RLV_HIL/float64_t" shortDescription="last sensor velocity [m/s, I]" />
        <xtce:Parameter name="v_I_m_s_3" parameterTypeRef="/RLV_HIL/float64_t" shortDescription="last sensor velocity [m/s, I]" />
        <xtce:Parameter name="q_BI_1" parameterTypeRef="/RLV_HIL/float64_t" shortDescription="last sensor attitude [scalar-last, B-&gt;I]" />
        <xtce:Parameter name="q_BI_2" parameterTypeRef="/RLV_HIL/float64_t" shortDescription="last sensor attitude [scalar-last, B-&gt;I]" />
        <xtce:Parameter name="q_BI_3" parameterTypeRef="/RLV_HIL/float64_t" shortDescription="last sensor attitude [scalar-last, B-&gt;I]" />
        <xtce:Parameter name="q_BI_4" parameterTypeRef="/RLV_HIL/float64_t" shortDescription="last sensor attitude [scalar-last, B-&gt;I]" />
        <xtce:Parameter name="omega_B_rad_s_1" parameterTypeRef="/RLV_HIL/float64_t" shortDescription="last sensor angular velocity [rad/s, B]" />
        <xtce:Parameter name="omega_B_rad_s_2" parameterTypeRef="/RLV_HIL/float64_t" shortDescription="last sensor angular velocity [rad/s, B]" />
        <xtce:Parameter name="omega_B_rad_s_3" parameterTypeRef="/RLV_HIL/float64_t" shortDescription="last sensor angular velocity [rad/s, B]" />
        <xtce:Parameter name="thrust_n" parameterTypeRef="/RLV_HIL/float64_t" shortDescription="last commanded thrust [N vacuum]" />
        <xtce:Parameter name="gimbal_y_rad" parameterTypeRef="/RLV_HIL/float64_t" shortDescription="last commanded gimbal y [rad]" />
        <xtce:Parameter name="gimbal_z_rad" parameterTypeRef="/RLV_HIL/float64_t" shortDescription="last commanded gimbal z [rad]" />
        <xtce:Parameter name="fin_rad_1" parameterTypeRef="/RLV_HIL/float64_t" shortDescription="last commanded fins 1..4 [rad]" />
        <xtce:Parameter name="fin_rad_2" parameterTypeRef="/RLV_HIL/float64_t" shortDescription="last commanded fins 1..4 [rad]" />
        <xtce:Parameter name="fin_rad_3" parameterTypeRef="/RLV_HIL/float64_t" shortDescription="last commanded fins 1..4 [rad]" />
        <xtce:Parameter name="fin_rad_4" parameterTypeRef="/RLV_HIL/float64_t" shortDescription="last commanded fins 1..4 [rad]" />
        <xtce:Parameter name="plan_age_s" parameterTypeRef="/RLV_HIL/float64_t" shortDescription="age of the plan in use (-1: none) [s]" />
        <xtce:Parameter name="guidance_latency_s" parameterTypeRef="/RLV_HIL/float64_t" shortDescription="latency of the last guidance solve (-1: none) [s]" />
        <xtce:Parameter name="crc" parameterTypeRef="/RLV_HIL/uint16_t" shortDescription="CRC-16/CCITT-FALSE over all preceding bytes" />
      </xtce:ParameterSet>
      <xtce:ContainerSet>
        <xtce:SequenceContainer name="TELEMETRY" shortDescription="FSW -&gt; ground: fixed-rate flight-software telemetry: mode, counters, last sensor sample, last command">
          <xtce:EntryList>
            <xtce:ParameterRefEntry parameterRef="t_s" />
            <xtce:ParameterRefEntry parameterRef="mode" />
            <xtce:ParameterRefEntry parameterRef="flags" />
            <xtce:ParameterRefEntry parameterRef="scenario_id" />
            <xtce:ParameterRefEntry parameterRef="guidance_status" />
            <xtce:ParameterRefEntry parameterRef="plans_accepted" />
            <xtce:ParameterRefEntry parameterRef="cycle_slips" />
            <xtce:ParameterRefEntry parameterRef="sensor_accepted" />
            <xtce:ParameterRefEntry parameterRef="sensor_rejected" />
            <xtce:ParameterRefEntry parameterRef="m_kg" />
            <xtce:ParameterRefEntry parameterRef="r_I_m_1" />
            <xtce:ParameterRefEntry parameterRef="r_I_m_2" />
            <xtce:ParameterRefEntry parameterRef="r_I_m_3" />
            <xtce:ParameterRefEntry parameterRef="v_I_m_s_1" />
            <xtce:ParameterRefEntry parameterRef="v_I_m_s_2" />
            <xtce:ParameterRefEntry parameterRef="v_I_m_s_3" />
            <xtce:ParameterRefEntry parameterRef="q_BI_1" />
            <xtce:ParameterRefEntry parameterRef="q_BI_2" />
            <xtce:ParameterRefEntry parameterRef="q_BI_3" />
            <xtce:ParameterRefEntry parameterRef="q_BI_4" />
            <xtce:ParameterRefEntry parameterRef="omega_B_rad_s_1" />
            <xtce:ParameterRefEntry parameterRef="omega_B_rad_s_2" />
            <xtce:ParameterRefEntry parameterRef="omega_B_rad_s_3" />
            <xtce:ParameterRefEntry parameterRef="thrust_n" />
            <xtce:ParameterRefEntry parameterRef="gimbal_y_rad" />
            <xtce:ParameterRefEntry parameterRef="gimbal_z_rad" />
            <xtce:ParameterRefEntry parameterRef="fin_rad_1" />
            <xtce:ParameterRefEntry parameterRef="fin_rad_2" />
            <xtce:ParameterRefEntry parameterRef="fin_rad_3" />
            <xtce:ParameterRefEntry parameterRef="fin_rad_4" />
            <xtce:ParameterRefEntry parameterRef="plan_age_s" />
            <xtce:ParameterRefEntry parameterRef="guidance_latency_s" />
            <xtce:ParameterRefEntry parameterRef="crc" />
          </xtce:EntryList>
          <xtce:BaseContainer containerRef="/RLV_HIL/CCSDSPacket">
            <xtce:RestrictionCriteria>
              <xtce:ComparisonList>
                <xtce:Comparison parameterRef="/RLV_HIL/ccsds_apid" value="512" />
                <xtce:Comparison parameterRef="/RLV_HIL/ccsds_type" value="0" />
              </xtce:ComparisonList>
            </xtce:RestrictionCriteria>
          </xtce:BaseContainer>
        </xtce:SequenceContainer>
      </xtce:ContainerSet>
    </xtce:TelemetryMetaData>
  </xtce:SpaceSystem>
  <xtce:SpaceSystem name="COMMAND_ACK" shortDescription="APID 0x201, 32 bytes">
    <xtce:TelemetryMetaData>
      <xtce:ParameterSet>
        <xtce:Parameter name="code" parameterTypeRef="/RLV_HIL/CommandCode_t" shortDescription="CommandCode answered" />
        <xtce:Parameter name="status" parameterTypeRef="/RLV_HIL/AckStatus_t" shortDescription="AckStatus" />
        <xtce:Parameter name="reserved" parameterTypeRef="/RLV_HIL/uint16_t" shortDescription="must be 0" />
        <xtce:Parameter name="token" parameterTypeRef="/RLV_HIL/uint32_t" shortDescription="token of the command" />
        <xtce:Parameter name="echo_time_s" parameterTypeRef="/RLV_HIL/float64_t" shortDescription="time tag of the command packet [s]" />
        <xtce:Parameter name="crc" parameterTypeRef="/RLV_HIL/uint16_t" shortDescription="CRC-16/CCITT-FALSE over all preceding bytes" />
      </xtce:ParameterSet>
      <xtce:ContainerSet>
        <xtce:SequenceContainer name="COMMAND_ACK" shortDescription="FSW -&gt; ground: answer to every ground command (PING: round-trip check)">
          <xtce:EntryList>
            <xtce:ParameterRefEntry parameterRef="code" />
            <xtce:ParameterRefEntry parameterRef="status" />
            <xtce:ParameterRefEntry parameterRef="reserved" />
            <xtce:ParameterRefEntry parameterRef="token" />
            <xtce:ParameterRefEntry parameterRef="echo_time_s" />
            <xtce:ParameterRefEntry parameterRef="crc" />
          </xtce:EntryList>
          <xtce:BaseContainer containerRef="/RLV_HIL/CCSDSPacket">
            <xtce:RestrictionCriteria>
              <xtce:ComparisonList>
                <xtce:Comparison parameterRef="/RLV_HIL/ccsds_apid" value="513" />
                <xtce:Comparison parameterRef="/RLV_HIL/ccsds_type" value="0" />
              </xtce:ComparisonList>
            </xtce:RestrictionCriteria>
          </xtce:BaseContainer>
        </xtce:SequenceContainer>
      </xtce:ContainerSet>
    </xtce:TelemetryMetaData>
  </xtce:SpaceSystem>
  <xtce:SpaceSystem name="GROUND_COMMAND" shortDescription="APID 0x300, 24 bytes">
    <xtce:CommandMetaData>
      <xtce:MetaCommandSet>
        <xtce:MetaCommand name="GROUND_COMMAND" shortDescription="ground -&gt; FSW: arm, abort, set scenario, ping">
          <xtce:BaseMetaCommand metaCommandRef="/RLV_HIL/CCSDSCommand">
            <xtce:ArgumentAssignmentList>
              <xtce:ArgumentAssignment argumentName="ccsds_version" argumentValue="0" />
              <xtce:ArgumentAssignment argumentName="ccsds_type" argumentValue="1" />
              <xtce:ArgumentAssignment argumentName="ccsds_sec_hdr_flag" argumentValue="1" />
              <xtce:ArgumentAssignment argumentName="ccsds_apid" argumentValue="768" />
              <xtce:ArgumentAssignment argumentName="ccsds_seq_flags" argumentValue="3" />
              <xtce:ArgumentAssignment argumentName="ccsds_length" argumentValue="17" />
            </xtce:ArgumentAssignmentList>
          </xtce:BaseMetaCommand>
          <xtce:ArgumentList>
            <xtce:Argument name="code" argumentTypeRef="/RLV_HIL/CommandCode_t" shortDescription="CommandCode: 1 ARM, 2 ABORT, 3 SET_SCENARIO, 4 PING" />
            <xtce:Argument name="scenario_id" argumentTypeRef="/RLV_HIL/uint8_t" shortDescription="SET_SCENARIO: scenario id 0..255; else 0" />
            <xtce:Argument name="reserved" argumentTypeRef="/RLV_HIL/uint16_t" shortDescription="must be 0" />
            <xtce:Argument name="token" argumentTypeRef="/RLV_HIL/uint32_t" shortDescription="chosen by the ground, echoed in the COMMAND_ACK" />
            <xtce:Argument name="crc" argumentTypeRef="/RLV_HIL/uint16_t" shortDescription="CRC-16/CCITT-FALSE over all preceding bytes (computed by the sender)" />
          </xtce:ArgumentList>
          <xtce:CommandContainer name="GROUND_COMMAND_container">
            <xtce:EntryList>
              <xtce:ArgumentRefEntry argumentRef="code" />
              <xtce:ArgumentRefEntry argumentRef="scenario_id" />
              <xtce:ArgumentRefEntry argumentRef="reserved" />
              <xtce:ArgumentRefEntry argumentRef="token" />
              <xtce:ArgumentRefEntry argumentRef="crc" />
            </xtce:EntryList>
            <xtce:BaseContainer containerRef="/RLV_HIL/CCSDSCommand_container" />
          </xtce:CommandContainer>
        </xtce:MetaCommand>
      </xtce:MetaCommandSet>
    </xtce:CommandMetaData>
  </xtce:SpaceSystem>
</xtce:SpaceSystem>
