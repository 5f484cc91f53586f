<Task name="sampleTask" id="12345" priority="0.123"
permanent="0" replay="0" description="does consecutive sleeps">

  <Target id="1" name="sleeper" description="pseudo db id ">
  <Action filename="Sleep.xml" order="0" wall="0" last="0">
    <Parameter type="Int" value="5" name="var_sleepTime"
description="time to sleep"/>
  </Action>
  <Action filename="" wall="1" order="1" last="0"/>
  <Action filename="Sleep.xml" order="2" wall="0" last="0"/>
  <Action filename="" wall="1" order="3" last="0"/>
  <Action filename="" wall="0" order="4" last="1"/>
</Task>
