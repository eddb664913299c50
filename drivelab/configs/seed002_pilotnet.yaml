# The RC-car thesis's §3.2.1: PilotNet predicting steering (speed held by the controller), Adam 3e-4,
# MAE, L2 5e-4, upsampled steering bins of 0.01, three cameras with +-0.2.
# The seed002 suites run the rc realism profile: record in it.
#   drivelab record expert --demonstrator human-like --realism rc --style circuit \
#       --tracks circuit/train --laps 10 --cameras left,center,right --every 2 --out data/circuit10
#   drivelab train bc --config configs/seed002_pilotnet.yaml --out runs/pilotnet
method: bc
data: [data/circuit10]
model: pilotnet
targets: steering
cameras: [center, left, right]
epochs: 6
balance: upsample
eval_suites: [circuit/val, seed002-laps]
