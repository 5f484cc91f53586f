<ActionPool format="1" resource="base" nextTask="4" nextAction="4" nextRun="1" paused="0" robotPaused="0" tAve="5" tAveRuns="0" rng="1" selections="4">
  <PoolTask id="1" priority="0.05" focusRaised="1" set="0" paused="0" finishedSets="0" placeholder="1" failed="0">
    <Task name="Goto place" id="1" priority="0" permanent="0" replay="0" description="placeholder Task of a lone Action">
      <Action filename="GotoPlace.xml" order="0" wall="0" last="1"/>
    </Task>
    <ActionFile filename="GotoPlace.xml">
      <Action name="Goto place" sigma="0.0225, 0.0225, 0.01" place="*" lambda="0.2" time="0, 0" description="Experiments 1 and 3 (§7.2.1): a manually added Random goto: entering the pool it settles on one of the world's named free places, at random, as its location; reserving the base is driving there, and there is no aPlan" version="1"/>
    </ActionFile>
  </PoolTask>
  <PoolTask id="2" priority="0" focusRaised="0" set="0" paused="0" finishedSets="0" placeholder="1" failed="0">
    <Task name="Goto place" id="2" priority="0" permanent="0" replay="0" description="placeholder Task of a lone Action">
      <Action filename="GotoPlace.xml" order="0" wall="0" last="1"/>
    </Task>
    <ActionFile filename="GotoPlace.xml">
      <Action name="Goto place" sigma="0.0225, 0.0225, 0.01" place="*" lambda="0.2" time="0, 0" description="Experiments 1 and 3 (§7.2.1): a manually added Random goto: entering the pool it settles on one of the world's named free places, at random, as its location; reserving the base is driving there, and there is no aPlan" version="1"/>
    </ActionFile>
  </PoolTask>
  <PoolTask id="3" priority="0" focusRaised="0" set="0" paused="0" finishedSets="0" placeholder="1" failed="0">
    <Task name="Goto place" id="3" priority="0" permanent="0" replay="0" description="placeholder Task of a lone Action">
      <Action filename="GotoPlace.xml" order="0" wall="0" last="1"/>
    </Task>
    <ActionFile filename="GotoPlace.xml">
      <Action name="Goto place" sigma="0.0225, 0.0225, 0.01" place="*" lambda="0.2" time="0, 0" description="Experiments 1 and 3 (§7.2.1): a manually added Random goto: entering the pool it settles on one of the world's named free places, at random, as its location; reserving the base is driving there, and there is no aPlan" version="1"/>
    </ActionFile>
  </PoolTask>
  <PoolAction id="1" task="1" file="GotoPlace.xml" added="5.940002059" undone="0" remoteSent="0" group="4294967295">
    <Action name="Goto place" id="1" taskID="1" location="18.5, 1.5, -0.7854" sigma="0.0225, 0.0225, 0.01" place="C-corner" lambda="0.2" time="0, 0" description="Experiments 1 and 3 (§7.2.1): a manually added Random goto: entering the pool it settles on one of the world's named free places, at random, as its location; reserving the base is driving there, and there is no aPlan" version="1"/>
  </PoolAction>
  <PoolAction id="2" task="2" file="GotoPlace.xml" added="6.260000979000001" undone="0" remoteSent="0" group="4294967295">
    <Action name="Goto place" id="2" taskID="2" location="2, 10.5, 1.5708" sigma="0.0225, 0.0225, 0.01" place="D-shelf" lambda="0.2" time="0, 0" description="Experiments 1 and 3 (§7.2.1): a manually added Random goto: entering the pool it settles on one of the world's named free places, at random, as its location; reserving the base is driving there, and there is no aPlan" version="1"/>
  </PoolAction>
  <PoolAction id="3" task="3" file="GotoPlace.xml" added="6.560000949000001" undone="0" remoteSent="0" group="4294967295">
    <Action name="Goto place" id="3" taskID="3" location="10, 10, 1.5708" sigma="0.0225, 0.0225, 0.01" place="E-wall" lambda="0.2" time="0, 0" description="Experiments 1 and 3 (§7.2.1): a manually added Random goto: entering the pool it settles on one of the world's named free places, at random, as its location; reserving the base is driving there, and there is no aPlan" version="1"/>
  </PoolAction>
  <Stat file="GotoPlace.xml" mean="0" variance="0" runs="0" chosen="1"/>
  <Seen sender="apctl-30571" id="17491425843004662643"/>
  <Seen sender="apctl-30571" id="17491425843004662644"/>
  <Seen sender="apctl-30571" id="17491425843004662645"/>
  <Running action="1" stage="reserving"/>
</ActionPool>
