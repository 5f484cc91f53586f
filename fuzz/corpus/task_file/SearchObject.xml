<Task name="SearchObject" priority="0.2" permanent="0" replay="1" description="Experiment 2 (§7.1.2): search for a known object, starting over each time, at low priority">
  <Action filename="LookAround.xml" order="0" wall="0" last="1"/>
</Task>
