<Action name="Goto place" sigma="0.0225, 0.0225, 0.01" lambda="0.2" time="0, 0" description="Experiments 1 and 3 (§7.2.1): a manually added Random goto: its location, one of the world's free places, is given when it is added; reserving the base is driving there, and there is no aPlan" version="1">
</Action>
